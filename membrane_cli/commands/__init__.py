"""One module per command: the jobs that :func:`membrane_cli.runner.run_job` runs in a run folder.

==========================  ===============================================================
``indent``                  :mod:`~membrane_cli.commands.indent`
``penetration-energy``,     :mod:`~membrane_cli.commands.closed_forms`
``critical-inflation``
``failure-map``             :mod:`~membrane_cli.commands.failure_map`; its worker side (one
                            case, the table's rows) :mod:`~membrane_cli.commands.failure_cases`
``fit``                     :mod:`~membrane_cli.commands.fit` (G, J0, r0 from a measured curve)
``reproduce``               :mod:`~membrane_cli.commands.reproduce` (reruns the others)
``collect``                 :mod:`~membrane_cli.commands.collect` (reads run folders; no job, no
                            run folder of its own)
==========================  ===============================================================

A job is ``job(spec, run, ui, payload) -> (exit_code, summary)`` (see :mod:`membrane_cli.runner`);
its numbers come from :mod:`membrane_cli.api`, its figures from :mod:`membrane_cli.figures`.
This package's own module imports nothing, so a command loads only what it runs.
"""

#: command name -> (module, job function): what ``membrane run`` and ``reproduce`` dispatch by
JOBS = {
    "indent": ("membrane_cli.commands.indent", "indent_job"),
    "penetration-energy": ("membrane_cli.commands.closed_forms", "penetration_energy_job"),
    "critical-inflation": ("membrane_cli.commands.closed_forms", "critical_inflation_job"),
    "failure-map": ("membrane_cli.commands.failure_map", "failure_map_job"),
    "fit": ("membrane_cli.commands.fit", "fit_job"),
}


def job_for(command: str):
    """The job function of ``command`` (its module imported on first use)."""
    import importlib

    module, name = JOBS[command]
    return getattr(importlib.import_module(module), name)


def with_painters(kind: str, figures: bool, ui, body):
    """``body(painters)``: with the figure workers of ``kind`` when the run draws figures
    (:class:`~membrane_cli.figures.workers.Painters`, started now so that a worker imports
    matplotlib while this process computes), with None, and no figure code imported, when not."""
    if not figures:
        return body(None)
    from membrane_cli.figures.workers import Painters

    with Painters(kind, log=ui.debug) as painters:
        return body(painters)
