"""The one error family of rotor_twin.

- :class:`RotorTwinError`: root; the CLI and the nodes catch it.
- :class:`UserError`: something the user can fix (an argument, a file, a request); the CLI
  prints it as one line and exits with status 2.
- :class:`RotorFileError`: a rotor file that is malformed or physically impossible, naming the
  file, the entry and the problem.
- :class:`SolverError`: a computation on a valid model that failed (no convergence,
  ill-conditioning); its message says what to change.
"""

from __future__ import annotations


class RotorTwinError(Exception):
    """Root of every error rotor_twin raises on purpose."""


class UserError(RotorTwinError):
    """A mistake the user can fix: printed as one line, exit status 2."""


class RotorFileError(UserError, ValueError):
    """A rotor file that is malformed or physically impossible."""

    def __init__(self, source: str, entry: str, problem: str):
        self.source, self.entry, self.problem = source, entry, problem
        super().__init__(f"{source}: {entry}: {problem}")


class SolverError(RotorTwinError, RuntimeError):
    """A solver failed on a valid model; the message says what to change."""
