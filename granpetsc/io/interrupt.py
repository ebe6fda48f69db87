"""SIGINT/SIGTERM during a run become :class:`granpetsc.errors.Interrupted` (DESIGN §11).

``granpetsc run`` calls :func:`install` on every rank.  From then on a signal is handled in one of
two ways:

- immediate (the default): the handler raises ``Interrupted(signum)`` wherever the interpreter is,
  also inside a PETSc callback (petsc4py re-raises it out of ``TS.solve``).  A model that wants to
  save its state catches ``Interrupted`` in ``run``, writes the state atomically, sets
  ``exc.state_path`` and re-raises.
- deferred (inside ``with interrupt.deferred():``): the handler only records the signal; the model
  calls :func:`check` at points where its state is consistent (e.g. between chunks of steps), which
  raises ``Interrupted`` there.  With a communicator, :func:`check` is collective: every rank of it
  must call it at the same points, and all of them raise together when any one got a signal, so no
  rank is left waiting in a collective.  Compiled (numba) loops must run deferred: an exception
  raised while one returns is a ``SystemError``.

Under Open MPI's ``mpiexec`` the ranks always receive SIGTERM (mpiexec turns Ctrl-C into SIGTERM
of every rank) and mpiexec's own exit code is 1, whatever the ranks return.
"""

from __future__ import annotations

import contextlib
import signal
import threading

from granpetsc.errors import Interrupted

SIGNALS = (signal.SIGINT, signal.SIGTERM)


class _State:
    pending = 0        # number of the first signal received, 0 if none
    deferred = 0       # nesting depth of deferred()
    previous = None    # handlers replaced by install()


def _handler(signum, frame):
    if not _State.pending:
        _State.pending = signum
    if not _State.deferred:
        raise Interrupted(signum)


def install() -> None:
    """Handle SIGINT and SIGTERM as described above (main thread only; idempotent)."""
    if threading.current_thread() is not threading.main_thread() or _State.previous is not None:
        return
    _State.pending = 0
    _State.previous = {sig: signal.signal(sig, _handler) for sig in SIGNALS}


def uninstall() -> None:
    """Restore the handlers :func:`install` replaced and forget a pending signal."""
    if _State.previous is not None:
        for sig, old in _State.previous.items():
            signal.signal(sig, old if old is not None else signal.SIG_DFL)
        _State.previous = None
    _State.pending = 0


def pending() -> int:
    """The number of the signal received (0 if none) on this rank."""
    return _State.pending


@contextlib.contextmanager
def deferred():
    """Within this block a signal is only recorded; :func:`check` raises it."""
    _State.deferred += 1
    try:
        yield
    finally:
        _State.deferred -= 1


def check(comm=None) -> None:
    """Raise :class:`Interrupted` if a signal arrived (on any rank of the mpi4py ``comm``)."""
    signum = _State.pending
    if comm is not None and comm.size > 1:
        signum = comm.allreduce(signum, op=_max_op())
    if signum:
        raise Interrupted(signum)


def _max_op():
    from mpi4py import MPI

    return MPI.MAX
