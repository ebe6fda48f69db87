"""When a Simulation's callbacks run: schedules over the instants of a run.

A run passes through instants (:class:`Instant`) of five kinds: ``step`` (an accepted time step),
``phase`` (a phase instant of the drive cycle, :data:`numerics.output_phases` a cycle),
``segment_end`` (the end of an integrated cycle, of a run stopped within one, or of a steady
solve), ``pseudo_step`` (an accepted pseudo-step of a steady solve) and ``end`` (the run's end,
before its outputs are written). A :class:`Callback` pairs a schedule with a function of the
Simulation and the instant; schedules combine with ``|``::

    sim.add_callback(AtCycleEnds() | EveryWallSeconds(600.0, comm), write_my_snapshot)

and with ``&`` (all due).

The Simulation's own checkpoint writer and progress line are callbacks of this kind.
"""

from __future__ import annotations

import dataclasses
import time
from typing import Any, Callable

from granpetsc.simulation.stop import rank0_decides

#: The kinds of instant a run passes through.
EVENTS = ("step", "phase", "segment_end", "pseudo_step", "end")


@dataclasses.dataclass
class Instant:
    """One instant of a run (scaled time ``t``; ``X`` the state there, a PETSc Vec, None at a
    phase instant, which falls within a step: the tracker holds its sampled state; ``ts`` the
    time stepper, None in a steady solve; ``phase`` the phase index of a ``phase`` instant;
    ``step`` the step or pseudo-step number; ``reason`` why a segment ended: ``cycle_end`` (an
    exact restart point), ``end_time``, ``steady``, ``wall_time_limit`` or ``petsc_option``)."""

    event: str
    t: float
    X: Any
    step: int
    dt: float = 0.0
    ts: Any = None
    phase: int | None = None
    reason: str | None = None


class Schedule:
    """Base class: :meth:`due` says whether an instant is on the schedule."""

    def due(self, instant: Instant) -> bool:
        raise NotImplementedError

    def __or__(self, other):
        return AnyOf(self, other)

    def __and__(self, other):
        return AllOf(self, other)


class AnyOf(Schedule):
    """Due when any of ``schedules`` is (each is asked, so each sees every instant)."""

    def __init__(self, *schedules):
        self.schedules = schedules

    def due(self, instant):
        return any([s.due(instant) for s in self.schedules])


class AllOf(Schedule):
    """Due when all of ``schedules`` are, asked in order until one is not (a later one, e.g.
    :class:`EveryWallSeconds`, is asked only at the instants the earlier ones are due: they
    must decide alike on every rank)."""

    def __init__(self, *schedules):
        self.schedules = schedules

    def due(self, instant):
        return all(s.due(instant) for s in self.schedules)


class EveryStep(Schedule):
    """Every accepted time step."""

    def due(self, instant):
        return instant.event == "step"


class AtPhaseInstants(Schedule):
    """Every phase instant of the drive cycle (``numerics.output_phases`` a cycle)."""

    def due(self, instant):
        return instant.event == "phase"


class AtCycleEnds(Schedule):
    """The end of every integrated segment: each drive cycle (averaging window of a static
    cell), a run stopped within one, a steady solve."""

    def due(self, instant):
        return instant.event == "segment_end"


class EveryPseudoSteps(Schedule):
    """Every ``n``-th pseudo-step of a steady solve."""

    def __init__(self, n):
        self.n = int(n)

    def due(self, instant):
        return instant.event == "pseudo_step" and instant.step % self.n == 0


class AtEnd(Schedule):
    """The run's end."""

    def due(self, instant):
        return instant.event == "end"


class EveryWallSeconds(Schedule):
    """At a step or pseudo-step once ``seconds`` of wall time passed since this schedule was
    last due (or made); None never. Rank 0's clock decides for all ranks of ``comm`` (mpi4py),
    so the schedule is collective: every rank must ask at the same instants."""

    def __init__(self, seconds, comm):
        self.seconds = seconds
        self.comm = comm
        self.last = time.monotonic()

    def due(self, instant):
        if self.seconds is None or instant.event not in ("step", "pseudo_step"):
            return False
        due = rank0_decides(self.comm, time.monotonic() - self.last >= self.seconds)
        if due:
            self.last = time.monotonic()
        return due

    def reset(self):
        """Restart the interval now (something else wrote what this schedule guards)."""
        self.last = time.monotonic()


@dataclasses.dataclass
class Callback:
    """``run(simulation, instant)`` at the instants ``schedule`` is due."""

    schedule: Schedule
    run: Callable
