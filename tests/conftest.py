"""Shared fixtures of the CLI tests: a fake core that stands in for the continuation solver."""

from __future__ import annotations

import math

import numpy as np
import pytest

from membrane_cli.core.results import ALL_COLUMNS, Event, IndentResult, Stop


def fake_row(d_bar: float, J0: float, rho: float, r0: float, event: str = "") -> dict:
    """A plausible state row: smooth functions of d_bar with the right names and magnitudes."""
    row = {c: 0.0 for c in ALL_COLUMNS}
    row.update(
        d_bar=d_bar, phi_c1_bar=0.1 * math.sqrt(d_bar), phi_c2_bar=1 - 0.1 * math.sqrt(d_bar),
        area_c1_pct=5 * d_bar, area_c2_pct=8 * d_bar, lambda_0_bar=1 + d_bar**2, lambda_pi_bar=1 - 0.1 * d_bar,
        p_bar=1 + 0.3 * d_bar, F_bar=2 * d_bar, u_c2_over_rho=3 * math.sqrt(d_bar) / rho,
        E_over_AG=0.5 + d_bar, E_over_Ep=(0.5 + d_bar) / 0.4, E_over_Ep_thesis=(0.5 + d_bar) / 1.4,
        J_max_over_J0=r0**2 / J0 * (1 + 4 * d_bar**2), phi_J_max_bar=0.0, V_over_V0=1.0,
        lambda_0=r0 * (1 + d_bar**2), lambda_pi=r0, p=1.1, h_d=2 * r0 * (1 - d_bar), tau_c1=-0.5,
        min_tension=0.3, min_contact_pressure=0.01, min_gap=0.1, first_integral_spread=1e-10,
        volume_error=1e-12, bc_residual=1e-12, rms_residual=1e-7, mesh_nodes=200 + int(1000 * d_bar),
        solve_time_s=0.01, continuation="d", event=event,
    )
    return row


def fake_profile(d_bar: float, r0: float) -> dict:
    phi = np.linspace(0, np.pi, 41)
    h_d = 2 * r0 * (1 - d_bar)
    return {"phi": phi, "u": r0 * np.sin(phi), "h": h_d / 2 * (1 + np.cos(phi)), "lam": np.full(41, r0),
            "mu": np.full(41, r0), "J": np.full(41, r0**2), "T1": np.ones(41), "T2": np.ones(41),
            "p_c": np.zeros(41), "region": np.repeat([1, 2, 3], [5, 31, 5])}


class FakeCore:
    """Configurable stand-in for ``run_indentation``: a few rows, one event, one stop."""

    def __init__(self):
        self.calls = []
        self.wrinkling = []  # the wrinkling= of each call (kept apart: tests compare calls whole)
        self.n_rows = 5
        self.stop_reason = "local_failure"
        self.interrupt_after = None  # raise KeyboardInterrupt after this many on_state calls
        self.sabotage = None  # callable(n) run before emitting state n (e.g. break the folder)

    def __call__(self, material, *, r0, rho, pressure="volume", until=None, stop_on_energy=False,
                 profiles_at=(), tol=1e-6, path_tol=None, method="collocation", on_state=None,
                 stop_at_shank=False, keep_states=False, wrinkling="relax"):
        J0 = getattr(material, "J0", 15.0)
        self.calls.append(dict(J0=J0, r0=r0, rho=rho, pressure=pressure, until=until, tol=tol,
                               path_tol=path_tol, method=method, stop_on_energy=stop_on_energy,
                               profiles_at=tuple(profiles_at)))
        self.wrinkling.append(wrinkling)
        end = until if until is not None else 0.2
        ds = list(np.linspace(0, end, self.n_rows)) + [d for d in profiles_at if d < end]
        rows = []
        for n, d in enumerate(sorted(ds)):
            if self.sabotage is not None:
                self.sabotage(n)
            if self.interrupt_after is not None and n == self.interrupt_after:
                raise KeyboardInterrupt
            last = n == len(ds) - 1
            event = ("end_reached" if until else self.stop_reason) if last else ""
            row = fake_row(float(d), J0, rho, r0, "" if event == "end_reached" else event)
            rows.append(row)
            if on_state is not None:
                on_state(dict(row))
        reason = "end_reached" if until is not None else self.stop_reason
        events = [] if until is not None else [Event(reason, float(end), None, True, False, rows[-1])]
        events.insert(0, Event("energy_failure", 0.0, "corrected", False, True, rows[0]))
        return IndentResult(
            params=dict(J0=J0, rho=rho, r0=r0), rows=rows, events=events,
            stop=Stop(reason, float(end), "fake" if reason == "solver_failure" else "", rows[-1]),
            profiles={float(d): fake_profile(float(d), r0) for d in profiles_at if d < end},
            E_p=0.4, E_p_thesis=1.4, p0=1.1, warnings=[f"profile {d:g} beyond end" for d in profiles_at if d >= end],
            timings={"total_s": 0.01},
        )


@pytest.fixture
def fake_core(monkeypatch):
    """Replace the continuation with :class:`FakeCore` where the API looks it up."""
    fake = FakeCore()
    monkeypatch.setattr("membrane_cli.api._run_indentation", fake)
    return fake


@pytest.fixture
def invoke():
    """Run the CLI in-process (stdout and stderr kept apart) and return click's Result."""
    from typer.testing import CliRunner

    from membrane_cli.cli import app

    runner = CliRunner()

    def run(*args):
        return runner.invoke(app, [str(a) for a in args])

    return run


def run_folders(out):
    """The run folders under ``out`` (none if it does not exist)."""
    from pathlib import Path

    out = Path(out)
    return sorted(p for p in out.iterdir() if p.is_dir()) if out.exists() else []
