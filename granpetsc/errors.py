"""Exceptions that map to the CLI's exit codes (DESIGN §11)."""


class GranpetscError(Exception):
    """Base class of every error granpetsc reports to a user."""

    exit_code = 1


class InputError(GranpetscError):
    """Invalid scene or command line: exit code 2, nothing written.

    ``key`` is the dotted scene path at fault (``walls.base.restitution``), or None.
    """

    exit_code = 2

    def __init__(self, message, key=None):
        self.key = key
        super().__init__(f"{key}: {message}" if key else message)


class ParameterError(ValueError):
    """Raised by a plugin constructor for an unphysical parameter; the config layer adds the scene path."""

    def __init__(self, name, message):
        self.name = name
        super().__init__(message)


class SolverError(GranpetscError):
    """The solver could not continue (divergence, non-physical state): exit code 3."""

    exit_code = 3
