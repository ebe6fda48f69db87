"""Exceptions that map to the CLI's exit codes (DESIGN §11)."""

#: Characters of a user's value an error message echoes at most.
ECHO_LIMIT = 200


def shorten(value, limit: int = ECHO_LIMIT) -> str:
    """``repr(value)``, cut to about ``limit`` characters with its full length said."""
    text = repr(value)
    if len(text) <= limit:
        return text
    return f"{text[:limit]}... ({len(text)} characters)"


#: Exit code of a run that ended before its goal, outputs written (status ``truncated``: a PETSc
#: option or ``numerics.wall_time_limit_s``); also of a sweep with a point stopped that way.
EXIT_TRUNCATED = 4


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
        shown = key if key is None or len(key) <= ECHO_LIMIT else key[:ECHO_LIMIT] + "..."
        super().__init__(f"{shown}: {message}" if key else message)


class ParameterError(ValueError):
    """Raised by a plugin constructor for an unphysical parameter; the config layer adds the scene path."""

    def __init__(self, name, message):
        self.name = name
        super().__init__(message)


class SolverError(GranpetscError):
    """The solver could not continue (divergence, non-physical state): exit code 3."""

    exit_code = 3


class Interrupted(KeyboardInterrupt):
    """The run got SIGINT or SIGTERM (see :mod:`granpetsc.io.interrupt`): exit code 128 + signal.

    A ``KeyboardInterrupt`` (so ``except Exception`` does not swallow it).  A model that saves its
    state on the way out sets ``state_path`` (the file it wrote, atomically) and re-raises; the CLI
    prints it and records it in run.log.  ``step``/``time_s`` say where the run stopped, if known.
    """

    def __init__(self, signum, state_path=None):
        import signal

        self.signum = int(signum)
        try:
            self.signal_name = signal.Signals(self.signum).name
        except ValueError:
            self.signal_name = f"signal {self.signum}"
        self.state_path = state_path
        self.time_s = None
        super().__init__(f"interrupted by {self.signal_name}")

    @property
    def exit_code(self) -> int:
        """128 + the signal number: 130 for SIGINT, 143 for SIGTERM (the shell convention)."""
        return 128 + self.signum
