"""Fitting the membrane's modulus G, extensibility J0 and inflation r0 to a measured
force-indentation curve (``membrane fit``, issue 15).

Symbols (README "Physical units", :mod:`membrane_cli.units`):

=======  ===================================================================================
A        inflated radius r0 R, measured (the data's ``--inflated-radius``)
a        indenter radius, measured (``--indenter-radius``)
G        membrane modulus, shear modulus times thickness (N/m), unknown
J0       Varga parameter (2.117), unknown
r0       inflation r0/R, unknown; so the reference radius R = A / r0 and rho = a / R = a r0 / A
d_bar    d / (2 r0 R) = d / (2 A): fixed by the data, whatever the unknowns
F_bar    F / (G r0 R) (4.13), so the model force is F = G A F_bar(d_bar; J0, r0, rho)
c        2 / (J0 - 1), the fit's variable for J0 (:func:`to_internal`)
=======  ===================================================================================

One module per job, each with its method and measurements in its docstring:

- :mod:`~membrane_cli.fitting.data`: the curve read (:func:`read_curve`), validated and put in
  SI (:func:`prepare_data`), the fixed parameters checked;
- :mod:`~membrane_cli.fitting.model`: the forward model, one core path per (J0, r0) and F_bar
  at the data's d_bar (:class:`ForwardModel`);
- :mod:`~membrane_cli.fitting.search`: the fit variables, the objective with G projected out,
  the start grid and the optimizer;
- :mod:`~membrane_cli.fitting.report`: :class:`FitResult`, 95% intervals, correlations and the
  identifiability warnings;
- :mod:`~membrane_cli.fitting.predict`: the failure the fitted model predicts;
- :mod:`~membrane_cli.fitting.procedure`: :func:`fit`, which runs them in that order.

The names below are the package's public surface; import them from ``membrane_cli.fitting``.
"""

from .data import PARAMETERS, CurveFile, FitData, check_fix, load_fit_data, prepare_data, read_curve
from .model import (
    DEFAULT_TOL,
    KNOTS,
    Curve,
    ForwardModel,
    interpolate,
    model_domain,
    synthetic_curve,
)
from .predict import PREDICT_PATH_TOL, predicted_failure
from .procedure import fit
from .report import CORRELATION_LIMIT, FitResult
from .search import (
    FD_STEP,
    FTOL,
    GRID_R0_MAX,
    GRID_TOL,
    J0_MAX,
    MAX_NFEV,
    R0_MIN_STRAIN,
    STALL_TRIALS,
    VARIABLES,
    fd_scale,
    from_internal,
    interval,
    to_internal,
)

