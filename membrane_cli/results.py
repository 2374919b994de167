"""The result of one indentation case as a notebook sees it (:func:`membrane_cli.api.indent`).

:class:`IndentResult` is the core's record (:class:`membrane_cli.core.results.IndentResult`:
``rows``, ``events``, ``stop``, ``failure``, ``E_p``, ...) with what a researcher does next::

    res = api.indent(J0=15, rho=0.5, r0=1.5)[0]
    res                      # IndentResult(J15_rho0.5_r1.5, volume: local_failure at ..., ...)
    res.failure              # {"corrected": {"mode": "energy", "d_bar": 0.0}, "thesis": {...}}
    res.to_frame()           # the rows as a DataFrame (the columns of tables/<case>.csv)
    res.profile(0.3)         # the meridian at d/(2 r0) = 0.3, solved on demand
    res.profile_at_stop()    # ... at the stop (local failure here)
    res.plot("F_bar", ax=ax) # the CLI's Fig. 4.9 into your Axes
    res.plot_shape(ax=ax)    # the deformed shape at the stop, indenter and support to scale

Profiles come from the converged states the path kept (``keep_states``): at a computed state
it is evaluated on its collocation interpolant (no solve); between two it is one BVP solve
warm-started from both.  Where no state is kept (the shooting baseline) the path is run again
to that displacement with the core (for the shooting baseline too: the same state, within the
tolerance).  Where the path folds back in d the first state at ``d_bar`` along the path is meant.

pandas and matplotlib are imported when a method needs them, not with this module.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

from membrane_cli.core.results import ALL_COLUMNS
from membrane_cli.core.results import IndentResult as CoreIndentResult
from membrane_cli.summary import FORMULA_NAMES, clean_d_bar, failure_sentence, num

#: the default shape figure's states besides the stop, as fractions of the stop's displacement
SHAPE_FRACTIONS = (1 / 3, 2 / 3)

#: columns of a profile (tables/<case>_profile_<d_bar>.csv)
PROFILE_COLUMNS: tuple[str, ...] = ("phi", "u", "h", "lam", "mu", "J", "T1", "T2", "p_c", "region")


@dataclasses.dataclass(repr=False)
class IndentResult(CoreIndentResult):
    """One case's path, stop and failures, with profiles on demand and figures into an Axes.

    ``energy_formula``: the E_p formula :meth:`plot` and the repr speak of first (``corrected``
    or ``thesis``); ``method``: the path method that produced it.  Every field of the core's
    record is here unchanged (``rows``, ``events``, ``stop``, ``profiles``, ``E_p``, ...).
    """

    energy_formula: str = "corrected"
    method: str = "collocation"
    #: the path's own options (``until``, ``stop_on_energy``, ``stop_at_shank``): a path run again
    #: for a profile ends where this one did
    run_options: dict[str, Any] = dataclasses.field(default_factory=dict)

    @classmethod
    def from_core(cls, res: CoreIndentResult, *, energy_formula: str = "corrected",
                  method: str = "collocation", run_options: dict[str, Any] | None = None) -> "IndentResult":
        """Wrap the core's record (no copy of its rows)."""
        kw = {f.name: getattr(res, f.name) for f in dataclasses.fields(CoreIndentResult)}
        return cls(**kw, energy_formula=energy_formula, method=method, run_options=dict(run_options or {}))

    # --- what it is ---------------------------------------------------------------------------
    @property
    def case_id(self) -> str:
        from membrane_cli.specs import case_name

        p = self.params
        return case_name(p.get("J0"), p["rho"], p["r0"], p.get("material", "varga"))

    @property
    def material_name(self) -> str:
        return self.params.get("material", "varga")

    def failure_text(self) -> str:
        """The governing failure under each E_p formula in one sentence (the CLI's summary)."""
        first = self.rows[0] if self.rows else {}
        E0 = {"corrected": first.get("E_over_Ep"), "thesis": first.get("E_over_Ep_thesis")}
        stop = {"reason": self.stop.reason, "d_bar": self.stop.d_bar}
        return failure_sentence(self.failure, stop, energy_formula=self.energy_formula,
                                material=self.material_name, E0_over_Ep=E0)

    def __repr__(self) -> str:
        p = self.params
        head = f"{self.case_id}, {p.get('pressure', 'volume')}"
        stop = f"{self.stop.reason} at d/(2 r0) = {num(clean_d_bar(self.stop.d_bar))}"
        fails = []
        if self.material_name == "varga":
            for f in (self.energy_formula,) + tuple(k for k in self.failure if k != self.energy_formula):
                v = self.failure[f]
                where = f" at {num(clean_d_bar(v['d_bar']))}" if v["d_bar"] is not None else ""
                fails.append(f"{v['mode']}{where} ({FORMULA_NAMES[f]})")
        failure = f"; failure: {', '.join(fails)}" if fails else ""
        n = len(self.rows)
        return f"IndentResult({head}, {stop}, {n} state{'' if n == 1 else 's'}{failure})"

    def _repr_pretty_(self, printer, cycle) -> None:  # IPython: the same short text, not every row
        printer.text(repr(self))

    # --- tables -------------------------------------------------------------------------------
    def to_frame(self):
        """The rows as a pandas DataFrame, columns as in ``tables/<case>.csv`` (path order)."""
        import pandas as pd

        return pd.DataFrame(self.rows).reindex(columns=list(ALL_COLUMNS))

    def summary(self) -> dict[str, Any]:
        """The case's row of ``tables/summary.csv``."""
        from membrane_cli.summary import summary_row

        p = self.params
        return summary_row({"id": self.case_id, "J0": p.get("J0"), "rho": p["rho"], "r0": p["r0"],
                            "pressure": p.get("pressure"), "material": self.material_name,
                            "stop": {"reason": self.stop.reason, "d_bar": self.stop.d_bar},
                            "failure": self.failure})

    # --- profiles -----------------------------------------------------------------------------
    def _material(self):
        from membrane_cli.core.materials import make_material

        return make_material(self.material_name, self.params.get("J0"), self.params.get("stretch_limit"))

    def _stop_index(self) -> int:
        """Row index of the stop's state (the stop's own row, else the last row)."""
        for i in range(len(self.rows) - 1, -1, -1):
            if self.rows[i] is self.stop.row:
                return i
        return len(self.rows) - 1

    def profile_arrays(self, d_bar: float) -> dict[str, Any]:
        """The profile at ``d_bar`` as ``{column: numpy array}`` (see :meth:`profile`)."""
        d_bar = float(d_bar)
        reach = max([float(r["d_bar"]) for r in self.rows] + [float(self.stop.d_bar)])
        if not 0.0 <= d_bar <= reach + 1e-12:
            raise ValueError(f"'d_bar' must be in [0, {num(reach)}], the displacements of the path (it "
                             f"ended at {self.stop.reason}): {d_bar:g}")
        for dp, prof in self.profiles.items():
            if dp == d_bar:
                return dict(prof)
        if d_bar == 0.0:
            return sphere_profile(self._material(), self.params["r0"])
        if self.states is not None:
            got = self._profile_from_states(d_bar)
            if got is not None:
                return got
        return self._profile_by_rerun(d_bar)

    def profile(self, d_bar: float):
        """The meridian at d/(2 r0) = ``d_bar`` as a DataFrame (:data:`PROFILE_COLUMNS`: phi, u,
        h, lam, mu, J, T1, T2, p_c, region 1 cap / 4 shank / 2 free / 3 support), computed on
        demand: a kept state at that displacement is evaluated, else one BVP solve between the two
        kept states around it (or, without kept states, the path is run again to ``d_bar``)."""
        df = _frame(self.profile_arrays(d_bar))
        df.attrs["d_bar"] = float(d_bar)
        return df

    def profile_at_stop(self):
        """The meridian at the stop (the located failure, or wherever the path ended)."""
        df = _frame(self.stop_profile_arrays())
        df.attrs["d_bar"] = float(self.stop.d_bar)
        return df

    def stop_profile_arrays(self) -> dict[str, Any]:
        i = self._stop_index()
        if self._stop_state() is not None:
            from membrane_cli.core.measures import profile

            return profile(self._stop_state())
        if self.stop.d_bar == 0.0 or not self.rows or self.rows[i].get("continuation") == "exact":
            return sphere_profile(self._material(), self.params["r0"])
        return self._stop_profile_by_rerun()

    def shape_profiles(self, fractions: Sequence[float] = SHAPE_FRACTIONS, *,
                       solve: bool = True) -> list[tuple[float, dict, str]]:
        """The states of the default shape figure: the kept states nearest to these fractions of
        the stop's displacement, every requested profile (``profiles_at``), and the stop; as
        ``(d_bar, profile, tag)`` in path order.  Kept states are evaluated (no solve); without
        them (the shooting baseline) the stop's profile needs the path again, which ``solve=False``
        (the CLI) skips.  Only the stop (the inflated sphere) when the run stopped at d = 0."""
        stop_d = float(self.stop.d_bar)
        out: dict[float, tuple[dict, str]] = {}
        if stop_d > 0.0:
            for d, prof in self.state_profiles([f * stop_d for f in fractions]).items():
                if d < stop_d:
                    out[d] = (prof, "")
        for d, prof in self.profiles.items():
            out[float(d)] = (dict(prof), "requested")
        if solve or self._stop_state() is not None or stop_d == 0.0:
            tag = self.stop.reason.replace("_", " ") + " (stop)"
            out[stop_d] = (self.stop_profile_arrays(), tag)
        return [(d, prof, t) for d, (prof, t) in sorted(out.items())]

    def _stop_state(self):
        i = self._stop_index()
        if self.states is not None and 0 <= i < len(self.states):
            return self.states[i]
        return None

    def state_profiles(self, targets) -> dict[float, dict[str, Any]]:
        """Profiles of the kept states nearest to each displacement of ``targets`` (no solve;
        keyed by the state's own d_bar).  Empty without kept states."""
        if self.states is None:
            return {}
        from membrane_cli.core.measures import profile

        have = [(r["d_bar"], s) for r, s in zip(self.rows, self.states) if s is not None]
        out = {}
        for t in targets:
            if not have:
                break
            d, s = min(have, key=lambda ds: abs(ds[0] - t))
            out[float(d)] = profile(s)
        return out

    def _profile_from_states(self, d_bar: float):
        from membrane_cli.core.bvp import SolveFailure
        from membrane_cli.core.measures import profile
        from membrane_cli.core.guesses import blend
        from membrane_cli.core.continuation import MAX_NODES
        from membrane_cli.core.path_state import Continuation
        from membrane_cli.core.point import Point

        kept = [(r, s) for r, s in zip(self.rows, self.states) if s is not None]
        for r, s in kept:
            if r["d_bar"] == d_bar:
                return profile(s)
        for (ra, sa), (rb, sb) in zip(kept, kept[1:]):
            lo, hi = sorted((ra["d_bar"], rb["d_bar"]))
            if not lo <= d_bar <= hi:
                continue
            p = self.params
            P = Continuation(self._material(), p["r0"], p["rho"], p.get("pressure", "volume"),
                             p.get("tol", 1e-6), MAX_NODES)
            a = Point(sa, ra, ra["d_bar"], ra["lambda_0_bar"])
            b = Point(sb, rb, rb["d_bar"], rb["lambda_0_bar"])
            if (sa.problem.shank, sa.problem.wrinkled) != (sb.problem.shank, sb.problem.wrinkled):
                # the model changed between them: the nearer
                a = b = a if abs(d_bar - ra["d_bar"]) < abs(d_bar - rb["d_bar"]) else b
            P.shank, P.wrinkled = a.state.problem.shank, a.state.problem.wrinkled
            span = b.d_bar - a.d_bar
            t = (d_bar - b.d_bar) / span if span else 0.0
            try:
                return profile(P.solve("d", d_bar, *blend(a, b, t)).state)
            except SolveFailure:
                return None  # the rerun below lands on it with the continuation's step control
        return None

    def _rerun(self, **kw):
        """The case's path again with the core (``dense=False``: events only), as first run."""
        from membrane_cli.core.continuation import run_indentation

        p, o = self.params, self.run_options
        tol = p.get("tol", 1e-6)
        opts = dict(until=o.get("until"), stop_on_energy=o.get("stop_on_energy", False),
                    stop_at_shank=o.get("stop_at_shank", False), wrinkling=o.get("wrinkling", "relax"))
        opts.update(kw)
        return run_indentation(self._material(), r0=p["r0"], rho=p["rho"], pressure=p.get("pressure", "volume"),
                               tol=tol, dense=False, path_tol=max(tol, 1e-3), **opts)

    def _profile_by_rerun(self, d_bar: float) -> dict[str, Any]:
        # end a hair past d_bar: at exactly d_bar the end would be taken before the profile
        until = d_bar + 1e-6 if d_bar + 1e-6 < 1.0 else None
        res = self._rerun(until=until, profiles_at=(d_bar,))
        if d_bar not in res.profiles:
            raise ValueError(f"no state at d/(2 r0) = {d_bar:g}: the path ended at {res.stop.reason}, "
                             f"{num(res.stop.d_bar)}")
        return dict(res.profiles[d_bar])

    def _stop_profile_by_rerun(self) -> dict[str, Any]:
        from membrane_cli.core.measures import profile

        res = self._rerun(keep_states=True)
        states = [s for s in res.states or [] if s is not None]
        if not states:
            return sphere_profile(self._material(), self.params["r0"])
        return profile(states[-1])

    # --- figures ------------------------------------------------------------------------------
    def plot(self, y: str = "F_bar", ax=None, *, label: str | None = None, events: bool = True,
             title: bool = True, legend: bool = True, **line_kw):
        """Draw column ``y`` against d/(2 r0) into ``ax`` (a new figure if None) as the CLI draws
        it (labels, thresholds, event markers under ``energy_formula``, the parameters as the
        title, the legend); returns the Axes.  Call it again on the same Axes to overlay cases
        (``label`` names each; ``title=False``, ``legend=False`` leave those to you).

        ``y``: a column of :meth:`to_frame`, or ``"E_over_Ep"`` for the chosen formula's ratio.
        """
        from membrane_cli.figures.paths import CaseCurve, draw_quantity, finish_legend, title as params
        from membrane_cli.figures.style import user_pyplot

        frame = self.to_frame()
        _check_plot_args(y, ax, [c for c in frame.columns if c not in ("event", "continuation")] + ["E_over_Ep"])
        if ax is None:
            _, ax = user_pyplot().subplots()
        p = self.params
        curve = CaseCurve(label=label or "", frame=frame, pressure=p.get("pressure", "volume"),
                          material=self.material_name, J0=p.get("J0"), rho=p["rho"], r0=p["r0"],
                          stop_reason=self.stop.reason)
        draw_quantity(ax, [curve], y, energy_formula=self.energy_formula, events=events, line_kw=line_kw)
        if title:
            ax.set_title(params([curve]), fontsize="medium")
        if legend:
            finish_legend(ax)
        return ax

    def plot_shape(self, d_bar: float | None = None, ax=None, *, color_by: str = "J", colorbar: bool = True):
        """Draw the deformed meridian at ``d_bar`` (default: the stop) into ``ax`` with the
        indenter and the support to scale, coloured by J/J0 (``color_by="J"``) or the meridional
        tension (``"T1"``), with its colour bar; returns the Axes."""
        from membrane_cli.figures.shapes import COLOR_BY, draw_shape, site_of
        from membrane_cli.figures.style import user_pyplot

        import numbers

        if d_bar is not None and (isinstance(d_bar, bool) or not isinstance(d_bar, numbers.Real)):
            raise TypeError(f"plot_shape(d_bar=...) takes a displacement d/(2 r0), not {type(d_bar).__name__}"
                            " (the Axes goes as ax=...)")
        if color_by not in COLOR_BY:
            raise ValueError(f"color_by must be one of {', '.join(map(repr, COLOR_BY))}: {color_by!r}")
        if ax is None:
            _, ax = user_pyplot().subplots()
        at_stop = d_bar is None
        prof = self.stop_profile_arrays() if at_stop else self.profile_arrays(d_bar)
        p = self.params
        site = site_of(self.stop.reason, prof, self.rows[self._stop_index()]) if at_stop and self.rows else None
        tag = self.stop.reason.replace("_", " ") + " (stop)" if at_stop else ""
        lc = draw_shape(ax, prof, rho=p["rho"], r0=p["r0"], J0=p.get("J0"), color_by=color_by,
                        d_bar=float(self.stop.d_bar if at_stop else d_bar), site=site, tag=tag)
        if colorbar:
            ax.figure.colorbar(lc, ax=ax, label=COLOR_BY[color_by][0 if p.get("J0") else 1], shrink=0.85)
        return ax


def _check_plot_args(y, ax, columns) -> None:
    """``plot(y, ax)``: an Axes given as ``y`` (``res.plot(ax)``) or a column the table does
    not have drew an empty figure without a word."""
    if not isinstance(y, str):
        raise TypeError(f"plot(y=...) takes a column name, not {type(y).__name__}"
                        + (" (the Axes goes as ax=...: res.plot('F_bar', ax=ax))" if hasattr(y, "plot") else ""))
    if y not in columns:
        raise ValueError(f"plot: no column {y!r}; one of {', '.join(columns)}")


def sphere_profile(material, r0: float, n: int = 200) -> dict[str, Any]:
    """The inflated sphere (d = 0) as a profile: lam = mu = r0, resting on the support."""
    import numpy as np

    phi = np.linspace(0.0, np.pi, n)
    w_l, w_m = material.tensions(r0, r0)
    full = np.full(n, float(r0))
    return {"phi": phi, "u": r0 * np.sin(phi), "h": r0 * (1.0 + np.cos(phi)), "lam": full, "mu": full.copy(),
            "J": full * full, "T1": np.full(n, float(w_l) / r0), "T2": np.full(n, float(w_m) / r0),
            "p_c": np.zeros(n), "region": np.full(n, 2)}


def _frame(prof: dict[str, Any]):
    import pandas as pd

    return pd.DataFrame({c: prof[c] for c in PROFILE_COLUMNS if c in prof})
