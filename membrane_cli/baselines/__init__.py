"""Baselines the core is measured against, not used by it.

* :mod:`~membrane_cli.baselines.shooting` -- the thesis's own method (section 3.4): RK4 multiple
  shooting over two halves with a finite-difference Newton.
* :mod:`~membrane_cli.baselines.shooting_path` -- that method behind the core's interface
  (``membrane indent --method shooting``): continuation in d with step halving.
* :mod:`~membrane_cli.baselines.dop853` -- the same shooting problem integrated by DOP853 at
  rtol 1e-12, the independent reference the core is checked against.
* :mod:`~membrane_cli.baselines.tension_field` -- DOP853 shooting of the tension-field
  (hoop-wrinkled) equations, the independent check of the core's zone model.

The core (:mod:`membrane_cli.core`) imports nothing from here.
"""
