"""Run a model on the ranks that make it faster, let the others sleep.

A small continuum problem on several ranks is slower than on one: every residual pays the same
plugin (numpy) overhead on each rank, the ghost exchanges and reductions add latency, and
Open MPI busy-polls while it waits. A model class may say how many ranks a scene can use
(``useful_ranks(scene, size)``); the command runs it on a sub-communicator of that many ranks
and the remaining ranks wait without spinning (a non-blocking barrier polled with sleeps), then
share the outcome: the summary, or the error that the working ranks raised. The waiting ranks
take SIGINT/SIGTERM deferred (:func:`granpetsc.io.interrupt.deferred`): the working ranks stop
collectively and save their state, and every rank then raises the same
:class:`~granpetsc.errors.Interrupted` (with the working ranks' ``state_path``).
"""

import time

from granpetsc.errors import Interrupted
from granpetsc.io import interrupt

POLL_SECONDS = 0.01


def world_if_none(comm):
    """``comm``, or mpi4py's COMM_WORLD when it is None (the default of the particle models)."""
    if comm is not None:
        return comm
    from mpi4py import MPI

    return MPI.COMM_WORLD


def _wait(request):
    while not request.Test():
        time.sleep(POLL_SECONDS)


def _run(model_cls, scene, comm, outdir, resume):
    model = model_cls(scene, comm=comm)
    return model.run(outdir) if resume is None else model.run(outdir, resume=resume)


def run_model(model_cls, scene, comm, outdir, resume=None):
    """``model_cls(scene, comm=...).run(outdir[, resume=resume])`` on the useful ranks of mpi4py
    ``comm``.

    Returns the summary on every rank (``solved_on_ranks`` added when fewer ranks worked) and
    re-raises on every rank an error (or the interruption) the working ranks raised.
    """
    useful = getattr(model_cls, "useful_ranks", None)
    ranks = comm.size if useful is None else max(1, min(comm.size, int(useful(scene, comm.size))))
    if ranks == comm.size:
        return _run(model_cls, scene, comm, outdir, resume)
    from mpi4py import MPI

    working = comm.rank < ranks
    sub = comm.Split(0 if working else MPI.UNDEFINED, comm.rank)
    outcome = None
    try:
        if working:
            try:
                summary = dict(_run(model_cls, scene, sub, outdir, resume) or {})
                summary["ranks"] = comm.size
                summary["solved_on_ranks"] = ranks
                outcome = ("ok", summary)
            except Interrupted as exc:
                outcome = ("interrupted", (exc.signum, exc.state_path, exc.time_s))
                raise
            except Exception as exc:  # shared with the sleeping ranks, then raised here too
                outcome = ("error", exc)
                raise
    finally:
        with interrupt.deferred():
            _wait(comm.Ibarrier())
        outcome = comm.bcast(outcome, root=0)
        if sub != MPI.COMM_NULL:
            sub.Free()
    kind, value = outcome
    if kind == "error":
        raise value
    if kind == "interrupted":
        signum, state_path, time_s = value
        exc = Interrupted(signum, state_path=state_path)
        exc.time_s = time_s
        raise exc
    return value
