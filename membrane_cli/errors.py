"""One exception base for the project; each subclass also subclasses a built-in.

The CLI maps these to exit codes and one-line messages (see ``membrane_cli.cli``).
"""


class MembraneError(Exception):
    """Base class of every error this package raises on purpose."""

    exit_code = 1


class SpecError(MembraneError, ValueError):
    """Bad input: a parameter breaks a rule. Raised before any work starts (exit code 2)."""

    exit_code = 2


class SolverError(MembraneError, RuntimeError):
    """The numerical solver could not produce a trustworthy state (exit code 3)."""

    exit_code = 3


class OutputError(MembraneError, OSError):
    """A run folder or output file cannot be written (exit code 4 mid-run, 2 when checked up front)."""

    exit_code = 4
