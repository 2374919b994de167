"""A converged state on the path: the record every step, guess and located event passes on.

Its own module because both the solves (:mod:`~membrane_cli.core.path_state`) and the guesses
between states (:mod:`~membrane_cli.core.guesses`) take it, and the solves use the guesses.
"""

from __future__ import annotations

from dataclasses import dataclass

from .bvp import State


@dataclass
class Point:
    """A converged state on the path with its row and path coordinates."""

    state: State
    row: dict
    d_bar: float
    l_bar: float  # lam(0) / r0

    def coordinate(self, control: str) -> float:
        """The path coordinate prescribed by ``control`` ("d" or "lambda_0")."""
        return self.l_bar if control == "lambda_0" else self.d_bar
