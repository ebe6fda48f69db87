"""Cycle bookkeeping during a run: phase snapshots, cycle averages, periodic-state detection, budget.

The tracker is the TS post-step callback. After each accepted step it walks the phase instants crossed by the
step (interpolating the state with ``TS.interpolate``), accumulates trapezoidal time integrals of
the state and of the energy-budget rates, closes a cycle at each multiple of the period and stops
the run (``TS_CONVERGED_USER``) once the relative L2 change of the cycle-averaged φ and θ between
consecutive cycles is below ``numerics.periodic_tol`` after ``numerics.min_cycles`` cycles. A cell
without a drive period is tracked the same way in windows of √(d/g): that detects a steady state.
"""

import logging
import math
import time

import numpy as np
from petsc4py import PETSc

from granpetsc.diagnostics.integrals import INTEGRALS, integrals
from granpetsc.grid import PHI, THETA

log = logging.getLogger("granpetsc.progress")

STEADY_WINDOW = 1.0   # √(d/g): averaging window of runs without a drive period
DT_COLLAPSE = 1e-9    # time steps below this fraction of the period (or of √(d/g)) ...
COLLAPSE_STEPS = 50   # ... this many times in a row end the run as diverged

RATES = ("input_rate", "wall_loss_rate", "dissipation_rate", "base_flux_in", "base_phi",
         "base_theta")


class CycleTracker:
    """Monitor for :class:`granpetsc.hydro.model.KineticRZModel` runs (scaled units throughout)."""

    def __init__(self, model, t_end):
        self.model = model
        self.grid = model.grid
        self.disc = model.disc
        num = model.scene.numerics
        #: A static cell is tracked in windows of STEADY_WINDOW time units: the same cycle-change
        #: test then detects a steady state.
        self.steady = model.period is None
        self.period = STEADY_WINDOW if self.steady else model.period
        self.phases = 1 if self.steady else num.output_phases
        self.tol = num.periodic_tol
        self.min_cycles = num.min_cycles
        self.t_end = t_end
        self.series = {"t": [], "dt": [], "snes_iterations": []}
        self.series.update({k: [] for k in INTEGRALS})
        self.cycles_run = 0
        self.periodic = False
        self.cycle_change = None
        self.changes = []
        self.last_cycle = None        # dict: average (owned array), phases, budget
        self._open_cycle()
        self._prev = None              # (t, owned state copy, integrals)
        self._work = self.grid.da.createGlobalVec()
        self._clock = time.perf_counter()
        self._next_event = 0
        self._tiny_steps = 0
        self.collapsed = False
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
        return self.grid.owned(vec).copy(), integrals(self.disc, t, vec)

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
            if self.cycles_run >= self.min_cycles and self.cycle_change < self.tol:
                self.periodic = True
        self._open_cycle()
        self._energy_start = ints["energy"]

    # ---------------------------------------------------------------- monitor
    def start(self, ts, X):
        """Record the initial state (call once before ``TS.solve``)."""
        x0, i0 = self.grid.owned(X).copy(), integrals(self.disc, ts.getTime(), X)
        self._record(ts.getTime(), ts.getTimeStep(), self.newton_offset + ts.getSNESIterations(),
                     i0)
        self._prev = (ts.getTime(), x0, i0)
        self._energy_start = i0["energy"]
        if self.period:
            self._phase_states[0] = x0
            self._next_event = 1

    def record_pseudo_step(self, step, dtau, newton_iterations, X):
        """Time series entry of a pseudo-step of a steady solve (t = the step's number)."""
        self._record(float(step), dtau, newton_iterations, integrals(self.disc, 0.0, X))

    def close_steady(self, X):
        """A steady state solved, not marched: the final state stands for the average and its
        instantaneous energy rates for the budget (over a window of unit length)."""
        x, ints = self.grid.owned(X).copy(), integrals(self.disc, 0.0, X)
        budget = {k: ints[k] for k in RATES}
        budget["energy_change"] = 0.0
        self.last_cycle = {"average": x, "phases": {}, "budget": budget, "t_start": -1.0,
                           "t_end": 0.0}
        self.periodic = True

    def restart(self, ts, X):
        """Continue from a state that jumped at the current time (an accelerated cycle start):
        it opens the new cycle, and its energy starts the cycle's budget."""
        t = ts.getTime()
        x, ints = self.grid.owned(X).copy(), integrals(self.disc, t, X)
        self._prev = (t, x, ints)
        self._energy_start = ints["energy"]
        self._phase_states[0] = x

    def post_step(self, ts):
        """TS post-step callback: bookkeeping after every accepted step; stops a periodic run.

        A run whose accepted steps stay below :data:`DT_COLLAPSE` × dt_ref for
        :data:`COLLAPSE_STEPS` steps in a row is stopped as diverged (``TS_DIVERGED_STEP_REJECTED``):
        the state is then singular (typically approaching close packing) and would never finish.
        """
        t, X = ts.getTime(), ts.getSolution()
        dt_ref = self.period
        self._tiny_steps = self._tiny_steps + 1 if ts.getTimeStep() < DT_COLLAPSE * dt_ref else 0
        if self._tiny_steps >= COLLAPSE_STEPS:
            self.collapsed = True
            ts.setConvergedReason(PETSc.TS.ConvergedReason.DIVERGED_STEP_REJECTED)
            return
        x1, i1 = self.grid.owned(X).copy(), integrals(self.disc, t, X)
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
                self._progress(ts, te, phase)
                self._phase_states[phase] = xe
                t0, x0, i0 = te, xe, ie
                self._next_event += 1
                if self.periodic:
                    ts.setConvergedReason(PETSc.TS.ConvergedReason.CONVERGED_USER)
                    break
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

    def _progress(self, ts, t, phase):
        """Rank-0 progress line: INFO at each cycle end, DEBUG at the other phases."""
        if self.grid.comm.getRank() != 0:
            return
        elapsed = time.perf_counter() - self._clock
        frac = min(t / self.t_end, 1.0) if self.t_end else 1.0
        eta = elapsed * (1.0 - frac) / frac if frac > 0 else float("nan")
        change = "—" if self.cycle_change is None else f"{self.cycle_change:.2e}"
        log.log(logging.INFO if phase == 0 else logging.DEBUG,
                "cycle %d phase %d/%d  t* = %.4g  dt* = %.3g  steps %d  Newton its %d  "
                "change %s  elapsed %.1f s  ETA ≤ %.0f s", self.cycles_run, phase, self.phases, t,
                ts.getTimeStep(), ts.getStepNumber(), self.newton_offset + ts.getSNESIterations(),
                change, elapsed, eta)

    # ------------------------------------------------------------- checkpoint
    def save(self, fields):
        """Put the whole bookkeeping into ``fields`` (a :class:`granpetsc.hydro.checkpoint.Fields`;
        collective: owned arrays are gathered)."""
        g = "tracker"
        for k, v in self.series.items():
            fields.plain(f"{g}/series/{k}", v)
        fields.plain(f"{g}/changes", self.changes)
        for name, value in (("cycles_run", self.cycles_run), ("periodic", self.periodic),
                            ("cycle_change", self.cycle_change), ("next_event", self._next_event),
                            ("tiny_steps", self._tiny_steps), ("collapsed", self.collapsed),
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
        self.series = {k: loaded.plain(f"{g}/series/{k}").tolist() for k in self.series}
        self.changes = loaded.plain(f"{g}/changes").tolist()
        self.cycles_run = int(a["cycles_run"])
        self.periodic = bool(a["periodic"])
        self.cycle_change = a["cycle_change"]
        self._next_event = int(a["next_event"])
        self._tiny_steps = int(a["tiny_steps"])
        self.collapsed = bool(a["collapsed"])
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

    def budget(self):
        """Energy budget of the last complete cycle (scaled), with ``imbalance_rel``."""
        if self.last_cycle is None:
            return None
        b = dict(self.last_cycle["budget"])
        residual = (b["energy_change"] - b["input_rate"] + b["wall_loss_rate"]
                    + b["dissipation_rate"])
        scale = abs(b["input_rate"]) if b["input_rate"] else float("nan")
        b["imbalance_rel"] = abs(residual) / scale
        return b
