"""When a run ends: the stop criteria of a Simulation, each an object with its own state.

The Simulation asks them, and only them, whether to go on: :class:`EndTime` (the run's goal),
:class:`PeriodicState` (the cycle-to-cycle change of the cycle average, thesis §4.2's periodic
state; a steady state for a static cell), :class:`StepCollapse` (a time step that collapsed: the
run diverged) and :class:`WallClockLimit` (an allocation's time: the run stops resumably).
"""

import math
import time

#: time steps below this fraction of the period (or of √(d/g)) ...
DT_COLLAPSE = 1e-9
#: ... this many times in a row end the run as diverged
COLLAPSE_STEPS = 50


def reached(t, goal):
    """Whether time ``t`` has reached ``goal`` (to a relative 1e-12: TS lands on it by round-off)."""
    return t >= goal * (1.0 - 1e-12)


def rank0_decides(comm, flag):
    """``flag`` as rank 0 of mpi4py ``comm`` has it, on every rank (collective when size > 1):
    a decision taken on rank 0's clock."""
    return comm.bcast(flag, root=0) if comm.size > 1 else flag


class EndTime:
    """The run's goal ``t_end`` (scaled time), :func:`reached` to a relative 1e-12."""

    def __init__(self, t_end):
        self.t_end = float(t_end)

    def reached(self, t):
        return reached(t, self.t_end)


class PeriodicState:
    """Periodic (or steady) once the relative L2 change of the cycle-averaged φ and θ between
    consecutive cycles (:attr:`CycleTracker.cycle_change`) is below ``tol`` after at least
    ``min_cycles`` cycles (``numerics.periodic_tol``, ``numerics.min_cycles``)."""

    def __init__(self, tol, min_cycles):
        self.tol = float(tol)
        self.min_cycles = int(min_cycles)

    def reached(self, tracker):
        change = tracker.cycle_change
        return (change is not None and tracker.cycles_run >= self.min_cycles
                and change < self.tol)


class StepCollapse:
    """Diverged when :data:`COLLAPSE_STEPS` accepted steps in a row are shorter than
    :data:`DT_COLLAPSE` × ``dt_ref`` (the period, or √(d/g)): the state is then singular
    (typically approaching close packing) and the run would never finish."""

    def __init__(self, dt_ref):
        self.dt_ref = float(dt_ref)
        self.tiny_steps = 0
        self.collapsed = False

    def after_step(self, dt):
        """Count an accepted step of size ``dt``; True once the run has collapsed."""
        self.tiny_steps = self.tiny_steps + 1 if dt < DT_COLLAPSE * self.dt_ref else 0
        self.collapsed = self.tiny_steps >= COLLAPSE_STEPS
        return self.collapsed


class WallClockLimit:
    """``numerics.wall_time_limit_s`` of wall time from the start of this process's run (None:
    no limit); rank 0's clock decides for every rank (``comm``: mpi4py)."""

    def __init__(self, seconds, comm):
        self.seconds = seconds
        self.comm = comm
        self.deadline = math.inf if seconds is None else time.monotonic() + float(seconds)

    def reached(self):
        """Collective: True on every rank once rank 0's clock passed the deadline."""
        if self.seconds is None:
            return False
        return rank0_decides(self.comm, time.monotonic() >= self.deadline)
