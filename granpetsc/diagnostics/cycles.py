"""Cycle bookkeeping during a run: phase snapshots, cycle averages, cycle-to-cycle change, budget.

The tracker is a Simulation's step callback (:mod:`granpetsc.simulation.continuum`). After each
accepted step it walks the phase instants crossed by the step (interpolating the state with
``TS.interpolate``) and samples the state there, accumulates trapezoidal time integrals of the
state and of the energy-budget rates, and closes a cycle at each multiple of the period, where it
measures the relative L2 change of the cycle-averaged φ and θ against the previous cycle. It
decides nothing: when that change means a periodic state is the Simulation's stop criterion
(:class:`granpetsc.simulation.stop.PeriodicState`). A cell without a drive period is tracked the
same way in windows of √(d/g): the same change then detects a steady state.
"""

import math

import numpy as np

from granpetsc.diagnostics.integrals import INTEGRALS
from granpetsc.grid import PHI, THETA

STEADY_WINDOW = 1.0   # √(d/g): averaging window of runs without a drive period

RATES = ("input_rate", "wall_loss_rate", "dissipation_rate", "base_flux_in", "base_phi",
         "base_theta")


class CycleTracker:
    """Phase samples, cycle averages and energy budget of a continuum run (scaled units).

    ``grid``: the model's :class:`~granpetsc.grid.Grid`; ``measure(t, X)``: the integrals of
    :data:`~granpetsc.diagnostics.integrals.INTEGRALS` of state ``X`` at time ``t``; ``period``:
    the drive period (None: a static cell, tracked in windows of :data:`STEADY_WINDOW`);
    ``phases``: samples per cycle. ``on_phase(ts, t, phase)``, if set, is called at every phase
    instant (the Simulation's progress report).
    """

    def __init__(self, grid, measure, period, phases):
        self.grid = grid
        self.measure = measure
        #: A static cell is tracked in windows of STEADY_WINDOW time units: the same cycle-change
        #: test then detects a steady state.
        self.steady = period is None
        self.period = STEADY_WINDOW if self.steady else period
        self.phases = 1 if self.steady else phases
        self.on_phase = None
        self.series = {"t": [], "dt": [], "snes_iterations": []}
        self.series.update({k: [] for k in INTEGRALS})
        self.cycles_run = 0
        self.cycle_change = None
        self.changes = []
        self.last_cycle = None        # dict: average (owned array), phases, budget
        self._open_cycle()
        self._prev = None              # (t, owned state copy, integrals)
        self._work = self.grid.da.createGlobalVec()
        self._next_event = 0
        #: Newton iterations of the time steppers of earlier segments (each drive cycle is
        #: integrated by a fresh TS, whose counter starts at zero): added to ``snes_iterations``.
        self.newton_offset = 0

    # ----------------------------------------------------------------- events
    def _event_time(self, k):
        """Time of the k-th phase instant (k = cycle·phases + phase)."""
        return k * self.period / self.phases

    def _open_cycle(self):
        self._avg = None
        self._span = 0.0
        self._budget = {k: 0.0 for k in RATES}
        self._phase_states = {}
        self._energy_start = None

    def _accumulate(self, t0, x0, i0, t1, x1, i1):
        dt = t1 - t0
        if dt <= 0.0:
            return
        piece = 0.5 * dt * (x0 + x1)
        self._avg = piece if self._avg is None else self._avg + piece
        self._span += dt
        for k in RATES:
            self._budget[k] += 0.5 * dt * (i0[k] + i1[k])

    def _state(self, ts, t, X):
        """(owned state copy, integrals) at time t, interpolating within the last step if needed."""
        if abs(t - ts.getTime()) <= 1e-14 * max(1.0, abs(t)):
            vec = X
        else:
            ts.interpolate(t, self._work)
            vec = self._work
        return self.grid.owned(vec).copy(), self.measure(t, vec)

    def _close_cycle(self, t, ints):
        avg = self._avg / self._span
        budget = dict(self._budget)
        budget["energy_change"] = ints["energy"] - self._energy_start
        previous = self.last_cycle
        self.last_cycle = {"average": avg, "phases": self._phase_states, "budget": budget,
                           "t_start": t - self._span, "t_end": t}
        self.cycles_run += 1
        if previous is not None:
            num = den = 0.0
            for c in (PHI, THETA):
                num += float(np.sum((avg[..., c] - previous["average"][..., c]) ** 2))
                den += float(np.sum(avg[..., c] ** 2))
            num, den = self.grid.sum(num), self.grid.sum(den)
            self.cycle_change = math.sqrt(num / den) if den > 0 else 0.0
            self.changes.append(self.cycle_change)
        self._open_cycle()
        self._energy_start = ints["energy"]

    # ---------------------------------------------------------------- monitor
    def phase_state(self, phase):
        """This rank's owned block of the state sampled at ``phase`` of the open cycle."""
        return self._phase_states[phase]

    def start(self, ts, X):
        """Record the initial state (call once before ``TS.solve``)."""
        x0, i0 = self.grid.owned(X).copy(), self.measure(ts.getTime(), X)
        self._record(ts.getTime(), ts.getTimeStep(), self.newton_offset + ts.getSNESIterations(),
                     i0)
        self._prev = (ts.getTime(), x0, i0)
        self._energy_start = i0["energy"]
        if self.period:
            self._phase_states[0] = x0
            self._next_event = 1

    def record_pseudo_step(self, step, dtau, newton_iterations, X):
        """Time series entry of a pseudo-step of a steady solve (t = the step's number)."""
        self._record(float(step), dtau, newton_iterations, self.measure(0.0, X))

    def close_steady(self, X):
        """A steady state solved, not marched: the final state stands for the average and its
        instantaneous energy rates for the budget (over a window of unit length)."""
        x, ints = self.grid.owned(X).copy(), self.measure(0.0, X)
        budget = {k: ints[k] for k in RATES}
        budget["energy_change"] = 0.0
        self.last_cycle = {"average": x, "phases": {}, "budget": budget, "t_start": -1.0,
                           "t_end": 0.0}

    def restart(self, ts, X):
        """Continue from a state that jumped at the current time (an accelerated cycle start):
        it opens the new cycle, and its energy starts the cycle's budget."""
        t = ts.getTime()
        x, ints = self.grid.owned(X).copy(), self.measure(t, X)
        self._prev = (t, x, ints)
        self._energy_start = ints["energy"]
        self._phase_states[0] = x

    def post_step(self, ts):
        """Bookkeeping after an accepted step of ``ts``: phase samples, cycle integrals, cycle
        closes (a cycle ends at a step's end: the Simulation integrates cycle by cycle)."""
        t, X = ts.getTime(), ts.getSolution()
        x1, i1 = self.grid.owned(X).copy(), self.measure(t, X)
        self._record(t, ts.getTimeStep(), self.newton_offset + ts.getSNESIterations(), i1)
        t0, x0, i0 = self._prev
        if self.period:
            while self._event_time(self._next_event) <= t * (1.0 + 1e-12) + 1e-14:
                te = min(self._event_time(self._next_event), t)
                xe, ie = (x1, i1) if te == t else self._state(ts, te, X)
                self._accumulate(t0, x0, i0, te, xe, ie)
                phase = self._next_event % self.phases
                if phase == 0:
                    self._close_cycle(te, ie)
                self._phase_states[phase] = xe
                if self.on_phase is not None:
                    self.on_phase(ts, te, phase)
                t0, x0, i0 = te, xe, ie
                self._next_event += 1
        if t > t0:
            self._accumulate(t0, x0, i0, t, x1, i1)
        self._prev = (t, x1, i1)

    def _record(self, t, dt, newton_iterations, ints):
        s = self.series
        s["t"].append(t)
        s["dt"].append(dt)
        s["snes_iterations"].append(newton_iterations)
        for k in INTEGRALS:
            s[k].append(ints[k])

    # ------------------------------------------------------------- checkpoint
    def save(self, fields):
        """Put the whole bookkeeping into ``fields`` (a :class:`granpetsc.hydro.checkpoint.Fields`;
        collective: owned arrays are gathered)."""
        g = "tracker"
        fields.table(f"{g}/series", self.series)
        fields.plain(f"{g}/changes", self.changes)
        for name, value in (("cycles_run", self.cycles_run),
                            ("cycle_change", self.cycle_change), ("next_event", self._next_event),
                            ("span", self._span), ("energy_start", self._energy_start),
                            ("has_avg", self._avg is not None), ("has_prev", self._prev is not None),
                            ("has_last", self.last_cycle is not None),
                            ("phase_keys", sorted(self._phase_states) or [-1])):
            fields.attr(g, name, value)
        if self._avg is not None:
            fields.array(f"{g}/avg", self._avg)
        for k, v in self._budget.items():
            fields.attr(f"{g}/budget", k, v)
        for k, x in self._phase_states.items():
            fields.array(f"{g}/phase/{k}", x)
        if self._prev is not None:
            t, x, ints = self._prev
            fields.array(f"{g}/prev_x", x)
            fields.attr(f"{g}/prev", "t", t)
            for k, v in ints.items():
                fields.attr(f"{g}/prev", k, v)
        last = self.last_cycle
        if last is not None:
            fields.array(f"{g}/last/average", last["average"])
            for k, x in last["phases"].items():
                fields.array(f"{g}/last/phase/{k}", x)
            fields.attr(f"{g}/last", "t_start", last["t_start"])
            fields.attr(f"{g}/last", "t_end", last["t_end"])
            fields.attr(f"{g}/last", "phase_keys", sorted(last["phases"]) or [-1])
            for k, v in last["budget"].items():
                fields.attr(f"{g}/last_budget", k, v)

    def load(self, loaded):
        """Restore the state :meth:`save` stored (a :class:`granpetsc.hydro.checkpoint.Loaded`;
        collective). Replaces :meth:`start`."""
        g = "tracker"
        a = loaded.group(g)
        self.series = {k: v.tolist() for k, v in loaded.table(f"{g}/series", self.series).items()}
        self.changes = loaded.plain(f"{g}/changes").tolist()
        self.cycles_run = int(a["cycles_run"])
        self.cycle_change = a["cycle_change"]
        self._next_event = int(a["next_event"])
        self._span = float(a["span"])
        self._energy_start = a["energy_start"]
        self._avg = loaded.owned(f"{g}/avg") if a["has_avg"] else None
        self._budget = {k: float(v) for k, v in loaded.group(f"{g}/budget").items()}
        self._phase_states = {int(k): loaded.owned(f"{g}/phase/{int(k)}")
                              for k in np.atleast_1d(a["phase_keys"]) if int(k) >= 0}
        self._prev = None
        if a["has_prev"]:
            p = loaded.group(f"{g}/prev")
            t = float(p.pop("t"))
            self._prev = (t, loaded.owned(f"{g}/prev_x"), {k: float(v) for k, v in p.items()})
        self.last_cycle = None
        if a["has_last"]:
            last = loaded.group(f"{g}/last")
            self.last_cycle = {
                "average": loaded.owned(f"{g}/last/average"),
                "phases": {int(k): loaded.owned(f"{g}/last/phase/{int(k)}")
                           for k in np.atleast_1d(last["phase_keys"]) if int(k) >= 0},
                "budget": {k: float(v) for k, v in loaded.group(f"{g}/last_budget").items()},
                "t_start": float(last["t_start"]), "t_end": float(last["t_end"])}

    # ---------------------------------------------------------------- results
    def series_arrays(self):
        """Time series as numpy arrays (identical on every rank)."""
        return {k: np.asarray(v, dtype=float) for k, v in self.series.items()}
