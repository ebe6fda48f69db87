"""The Simulation of a continuum model: time loop, stop criteria, callbacks, checkpoints, outputs.

A :class:`ContinuumSimulation` runs a :class:`~granpetsc.hydro.model.KineticRZModel` (or its
1-D column): the model knows the physics and its PETSc objects (state, residual, Jacobian, the
configured TS, what a state means); the Simulation decides everything about the run:

- the time loop: drive cycle by drive cycle (averaging windows of √(d/g) for a static cell),
  each cycle by a fresh TS from the cycle's start state, time, step number and proposed step, so
  that the end of a cycle is a restart point a checkpoint captures completely; or the steady
  solve of a static cell (:class:`~granpetsc.hydro.steady.SteadySolver`);
- when it ends, only through :mod:`granpetsc.simulation.stop`: the goal time (``numerics.cycles``
  or ``numerics.end_time``), a periodic / steady state, a collapsed time step (diverged), the
  wall-clock limit ``numerics.wall_time_limit_s`` (truncated, resumable), or a PETSc option
  (``-ts_max_steps``, ``-ts_max_time``: truncated);
- after every step the :class:`~granpetsc.diagnostics.cycles.CycleTracker` (phase samples, cycle
  averages, energy budget) and the stop criteria; then the callbacks on their schedules
  (:mod:`granpetsc.simulation.schedule`; :meth:`ContinuumSimulation.add_callback` adds one): the
  progress line at every phase instant, the checkpoint writer after every cycle, every
  :data:`STEADY_CHECKPOINT_STEPS` pseudo-steps once :data:`STEADY_CHECKPOINT_MIN_S` passed since
  the last checkpoint, and every ``output.checkpoint_interval_s`` of wall time; on SIGINT/SIGTERM
  the checkpoint and :class:`~granpetsc.errors.Interrupted`;
- the outputs: one :class:`Outcome`, from which the model's
  :func:`~granpetsc.hydro.output.run_record` and the one builder of
  :mod:`granpetsc.simulation.record` make summary.json and result.h5.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import logging
import math
import os
import time

from granpetsc.diagnostics.cycles import STEADY_WINDOW, CycleTracker
from granpetsc.diagnostics.integrals import integrals
from granpetsc.errors import Interrupted, SolverError
from granpetsc.hydro import checkpoint
from granpetsc.hydro.model import STEADY_DT_MAX
from granpetsc.hydro.output import gather_owned, result_fields, run_record
from granpetsc.hydro.periodic import PeriodAccelerator
from granpetsc.hydro.steady import SteadySolver
from granpetsc.io import interrupt
from granpetsc.io.atomic import synced_together
from granpetsc.petsc_options import PETSc
from granpetsc.simulation.record import RunRecord, finish, write_result_files
from granpetsc.simulation.schedule import (
    AtCycleEnds, AtPhaseInstants, Callback, EveryPseudoSteps, EveryWallSeconds, Instant,
)
from granpetsc.simulation.stop import (
    EndTime, PeriodicState, StepCollapse, WallClockLimit, reached,
)

log = logging.getLogger("granpetsc.hydro")
progress_log = logging.getLogger("granpetsc.progress")

STEADY_CHECKPOINT_STEPS = 10  # pseudo-steps of a steady solve between checkpoints ...
#: ... once this many wall seconds passed since the last checkpoint (or the start): a crash loses
#: less work than that, and a solve shorter than it writes only its final checkpoint (on the 1-D
#: PEPT column, 120 cells, a checkpoint with its two fsyncs took 4.8 ms, three of its 1.7 ms
#: pseudo-steps; measured 2026-12-20 in-process as tools/kinetic_z_speed.py runs it)
STEADY_CHECKPOINT_MIN_S = 10.0


@dataclasses.dataclass
class Outcome:
    """How a run ended and what it recorded (scaled units): the Simulation's part of the run
    record. ``series``: the tracker's time series (numpy arrays); ``last_cycle``: the last closed
    cycle's window, states and energy integrals (``budget``; None before one closed);
    ``extra``: the run's own summary keys (steady-solver figures, truncation, resume, Anderson)."""

    status: str
    steps: int
    t_final: float
    series: dict
    cycles_run: int
    cycle_change: float | None
    changes: list
    last_cycle: dict | None
    phases_per_cycle: int
    extra: dict


def segment_index(t, length):
    """The number of the cycle (window of ``length``) that scaled time ``t`` lies in."""
    return int(math.floor(t / length * (1.0 + 1e-12) + 1e-9)) if length else 0


class ContinuumSimulation:
    """One run of continuum ``model`` writing into ``outdir`` (None: no checkpoints, no files,
    e.g. a test that integrates), continuing from checkpoint ``resume`` if given."""

    def __init__(self, model, outdir=None, resume=None):
        self.model = model
        self.scene = scene = model.scene
        self.outdir = outdir
        self.resume_path = resume
        self.comm = model.comm.tompi4py()
        num = scene.numerics
        if num.end_time is not None:
            t_end = num.end_time / model.scales.time
        elif model.period:
            t_end = num.cycles * model.period
        else:  # a static cell runs until steady (windows of √(d/g)), at most 10 windows a cycle
            t_end = 10.0 * num.cycles * STEADY_WINDOW
        self.tracker = CycleTracker(model.grid, functools.partial(integrals, model.disc),
                                    model.period, num.output_phases)
        self.tracker.on_phase = self._phase_instant
        self.end = EndTime(t_end)
        self.periodic = PeriodicState(num.periodic_tol, num.min_cycles)
        self.collapse = StepCollapse(self.tracker.period)
        self.wall_limit = WallClockLimit(num.wall_time_limit_s, self.comm)
        self.accelerator = None
        self.stop_reason = None       # "wall_time_limit" once that criterion stopped the run
        self._ts = None
        self._X = None
        self._pseudo_steps = 0
        self._clock = time.perf_counter()
        self._outputs = None   # the ExitStack of run(): the last segment's files synced together
        self._checkpoint_interval = EveryWallSeconds(scene.output.checkpoint_interval_s, self.comm)
        self._since_checkpoint = EveryWallSeconds(STEADY_CHECKPOINT_MIN_S, self.comm)
        #: :class:`~granpetsc.simulation.schedule.Callback` s run at the instants of the run
        self.callbacks = [
            Callback(AtPhaseInstants(), ContinuumSimulation._progress),
            Callback(AtCycleEnds()
                     | (EveryPseudoSteps(STEADY_CHECKPOINT_STEPS) & self._since_checkpoint)
                     | self._checkpoint_interval, ContinuumSimulation._checkpoint),
        ]

    def add_callback(self, schedule, run):
        """Run ``run(simulation, instant)`` at the instants ``schedule``
        (:mod:`granpetsc.simulation.schedule`) is due; after the Simulation's own callbacks."""
        self.callbacks.append(Callback(schedule, run))

    def fire(self, instant):
        """Run every callback whose schedule is due at ``instant`` (collective: every rank
        passes through the same instants)."""
        for callback in self.callbacks:
            if callback.schedule.due(instant):
                callback.run(self, instant)

    # ------------------------------------------------------------------ callbacks
    def _phase_instant(self, ts, t, phase):
        """The tracker's phase instant, fired to the callbacks (the sampled state is the
        tracker's, an owned array: ``tracker.phase_state(phase)``)."""
        self.fire(Instant("phase", t, None, ts.getStepNumber(), ts.getTimeStep(), ts=ts,
                          phase=phase))

    def _progress(self, instant):
        """Rank-0 progress line at a phase instant: INFO at each cycle end, DEBUG otherwise."""
        if self.comm.rank != 0:
            return
        tracker, ts, t = self.tracker, instant.ts, instant.t
        elapsed = time.perf_counter() - self._clock
        frac = min(t / self.end.t_end, 1.0) if self.end.t_end else 1.0
        eta = elapsed * (1.0 - frac) / frac if frac > 0 else float("nan")
        change = "—" if tracker.cycle_change is None else f"{tracker.cycle_change:.2e}"
        progress_log.log(
            logging.INFO if instant.phase == 0 else logging.DEBUG,
            "cycle %d phase %d/%d  t* = %.4g  dt* = %.3g  steps %d  Newton its %d  change %s  "
            "elapsed %.1f s  ETA ≤ %.0f s", tracker.cycles_run, instant.phase, tracker.phases, t,
            ts.getTimeStep(), ts.getStepNumber(), tracker.newton_offset + ts.getSNESIterations(),
            change, elapsed, eta)

    def _post_step(self, ts):
        """TS post-step: the collapse guard, the tracker, the wall-clock limit, (collectively) a
        pending SIGINT/SIGTERM (raises Interrupted), then the ``step`` callbacks."""
        if self.collapse.after_step(ts.getTimeStep()):
            ts.setConvergedReason(PETSc.TS.ConvergedReason.DIVERGED_STEP_REJECTED)
            return
        self.tracker.post_step(ts)
        if self.wall_limit.reached():
            self.stop_reason = "wall_time_limit"
            ts.setConvergedReason(PETSc.TS.ConvergedReason.CONVERGED_USER)
        if self.outdir is not None:
            interrupt.check(self.comm)
        self.fire(Instant("step", ts.getTime(), ts.getSolution(), ts.getStepNumber(),
                          ts.getTimeStep(), ts=ts))

    # ---------------------------------------------------------------- checkpoints
    def _checkpoint(self, instant):
        """The checkpoint writer (a callback): at a segment end (reason ``cycle_end`` marks an
        exact restart point), every few pseudo-steps, every ``output.checkpoint_interval_s``."""
        ts = instant.ts
        its = None if ts is None else self.tracker.newton_offset + ts.getSNESIterations()
        if instant.event == "segment_end":
            reason, its = instant.reason, None
        else:
            reason = "interval" if instant.event == "step" else "pseudo_step"
        self.write_checkpoint(instant.X, instant.t, instant.step, instant.dt, reason, its)

    def write_checkpoint(self, X, t, step, dt, reason, newton_iterations=None):
        """OUTDIR/checkpoint.h5 of state ``X`` at scaled time ``t`` (collective; None without
        an OUTDIR). ``reason`` "cycle_end" marks an exact restart point."""
        if self.outdir is None:
            return None
        path = os.path.join(self.outdir, checkpoint.CHECKPOINT)
        its = self.tracker.newton_offset if newton_iterations is None else newton_iterations
        checkpoint.write(path, self, X, t, step, dt, its,
                         segment_index(t, self.tracker.period), reason)
        self._checkpoint_interval.reset()
        self._since_checkpoint.reset()
        return path

    def save(self, fields):
        """The run's own state into a checkpoint's ``fields``: tracker, stop criteria, Anderson."""
        self.tracker.save(fields)
        fields.attr("simulation", "tiny_steps", self.collapse.tiny_steps)
        if self.accelerator is not None:
            self.accelerator.save(fields)

    def _live_state(self):
        """(X, t, step, dt, Newton iterations) of the time stepper or steady solve now."""
        ts = self._ts
        if ts is None:
            return self._X, 0.0, self._pseudo_steps, 0.0, self.tracker.newton_offset
        return (ts.getSolution(), ts.getTime(), ts.getStepNumber(), ts.getTimeStep(),
                self.tracker.newton_offset + ts.getSNESIterations())

    # ------------------------------------------------------------------ time loop
    def integrate(self, X, resume=None):
        """March global Vec ``X`` in place cycle by cycle until a stop criterion ends the run;
        returns the last TS. ``resume``: the :class:`~granpetsc.hydro.checkpoint.Loaded`
        checkpoint to continue from (``X`` already holds its state). A driven cell with
        ``numerics.periodic_acceleration: anderson`` replaces each cycle-end state by its
        Anderson extrapolation (:class:`~granpetsc.hydro.periodic.PeriodAccelerator`).
        Raises :class:`SolverError` if PETSc gives up or the step collapses."""
        model, tracker = self.model, self.tracker
        if model.period and self.scene.numerics.periodic_acceleration == "anderson":
            self.accelerator = PeriodAccelerator(model.grid, theta_floor=model.disc.theta_floor)
        if resume is None:
            t, step, dt = 0.0, 0, None
        else:
            a = resume.group("/")
            t, step, dt = float(a["t"]), int(a["step"]), float(a["dt"])
            tracker.newton_offset = int(a["newton_iterations"])
            self.collapse.tiny_steps = int(resume.group("simulation").get("tiny_steps", 0))
            if self.accelerator is not None:
                self.accelerator.load(resume)
        length = tracker.period
        while True:
            ts = model.make_ts(self.end.t_end, dt, self._post_step)
            t_stop = ts.getMaxTime()   # t_end, or an earlier -ts_max_time
            ts.setTime(t)
            ts.setStepNumber(step)
            if resume is None and step == 0:
                tracker.start(ts, X)
                if self.accelerator is not None:
                    self.accelerator.start(X)
            self._ts = ts
            if self.periodic.reached(tracker) or reached(t, t_stop):
                return ts            # resumed from a run's end
            segment = segment_index(t, length)
            cycle_end = (segment + 1) * length
            ts.setMaxTime(min(cycle_end, t_stop))
            model.solve_ts(ts, X, collapsed=lambda: self.collapse.collapsed)
            t, step, dt = ts.getTime(), ts.getStepNumber(), ts.getTimeStep()
            reached_cycle_end = reached(t, cycle_end)
            reached_stop = reached(t, t_stop)
            done = (self.stop_reason is not None or reached_stop
                    or not reached_cycle_end)   # a PETSc option (-ts_max_steps) stopped it
            periodic = self.periodic.reached(tracker)
            if self.accelerator is not None and not done and not periodic:
                if self.accelerator.update(X):
                    tracker.restart(ts, X)
            if done or periodic:
                self._last_segment()
            tracker.newton_offset += ts.getSNESIterations()
            if reached_cycle_end:
                reason = "cycle_end"
            elif reached_stop:
                reason = "end_time"
            else:
                reason = self.stop_reason or "petsc_option"
            self.fire(Instant("segment_end", t, X, step, dt, ts=ts, reason=reason))
            if done or periodic:
                return ts
            ts.destroy()

    def solve_steady(self, X, resumed=False):
        """Solve the steady equations from ``X`` in place; the tracker records every pseudo-step
        and then the steady state. Returns the :class:`SteadySolver`.

        The state is checkpointed every :data:`STEADY_CHECKPOINT_STEPS` pseudo-steps (once
        :data:`STEADY_CHECKPOINT_MIN_S` passed since the last checkpoint) and every
        ``output.checkpoint_interval_s``; a pending signal is taken after a pseudo-step, and so
        is the wall-clock limit (the solve then stops early: status truncated). ``resumed``:
        ``X`` and the tracker come from a checkpoint, whose pseudo-step count the numbering
        continues; the solve itself starts afresh from ``X``.
        """
        model, tracker = self.model, self.tracker
        model.set_default_options(steady=True)
        solver = SteadySolver(model, dt0=STEADY_DT_MAX)
        first = self._pseudo_steps if resumed else 0
        if not resumed:
            tracker.record_pseudo_step(0, 0.0, 0, X)

        def on_step(k, x):
            _, dtau, residual, its = solver.history[-1]
            self._pseudo_steps = first + k
            tracker.record_pseudo_step(first + k, dtau, its, x)
            if self.comm.rank == 0:
                log.log(logging.INFO if k % 10 == 0 else logging.DEBUG,
                        "pseudo-step %d  dτ* = %.3g  steady residual %.3e  Newton its %d",
                        first + k, dtau, residual, its)
            if self.wall_limit.reached():
                self.stop_reason = "wall_time_limit"
            self._X = x
            if self.outdir is not None:
                interrupt.check(self.comm)
            self.fire(Instant("pseudo_step", 0.0, x, first + k))
            return self.stop_reason is not None

        try:
            solver.solve(X, on_step=on_step)
        finally:
            model.clear_own_defaults()
        if self.stop_reason is None:
            tracker.close_steady(X)
        self._last_segment()
        self.fire(Instant("segment_end", 0.0, X, self._pseudo_steps,
                          reason="steady" if self.stop_reason is None else self.stop_reason))
        return solver

    # ---------------------------------------------------------------------- run
    def run(self):
        """Run the scene, write OUTDIR's result files; return the summary dict.

        On SIGINT/SIGTERM the state is checkpointed and :class:`~granpetsc.errors.Interrupted`
        raised with ``state_path`` and ``time_s`` set (the run is integrated inside
        :func:`granpetsc.io.interrupt.deferred`; the signal is taken collectively after a step).
        """
        with interrupt.deferred(), contextlib.ExitStack() as self._outputs:
            try:
                return self._run()
            except Interrupted as exc:
                X, t, step, dt, its = self._live_state()
                exc.state_path = self.write_checkpoint(X, t, step, dt, "signal", its)
                exc.time_s = t * self.model.scales.time
                if self.comm.rank == 0:
                    log.info("interrupted by %s at t = %.6g s (step %d): state written to %s",
                             exc.signal_name, exc.time_s, step, exc.state_path)
                raise

    def _last_segment(self):
        """From the last segment's end to the end of :meth:`run`, the files written (the last
        checkpoint, result.h5, result.xdmf) are fsync'ed together and renamed at the end
        (:func:`~granpetsc.io.atomic.synced_together`; should the outputs fail, the last
        checkpoint is not renamed: an earlier one stays)."""
        if self._outputs is not None:
            self._outputs.enter_context(synced_together())

    def _resume(self, X):
        """Load OUTDIR's checkpoint into ``X``, the tracker and the counters; its Loaded."""
        model = self.model
        loaded = checkpoint.read(self.resume_path, model)
        with X as a:
            a.reshape(model.grid.ny, model.grid.nx, -1)[...] = loaded.owned("state")
        self.tracker.load(loaded)
        attrs = loaded.group("/")
        self._pseudo_steps = int(attrs["step"])
        model.disc.function_evaluations = int(attrs["function_evaluations"])
        model.disc.jacobian_evaluations = int(attrs["jacobian_evaluations"])
        if self.comm.rank == 0:
            log.info("resumed from %s at t = %.6g s (step %d, %s)", self.resume_path,
                     attrs["t_s"], attrs["step"], "exact: a cycle end" if attrs.get("exact_resume")
                     else f"written at a {attrs.get('reason')}: the BDF history restarts")
        return loaded

    def _run(self):
        model, num = self.model, self.scene.numerics
        wall_start = time.perf_counter()
        self.scene_sha256 = checkpoint.scene_hash(self.scene)
        X = self._X = model.hydrostatic_state()
        loaded = self._resume(X) if self.resume_path is not None else None
        extra = {}
        steady = model.period is None and num.end_time is None and num.steady_solver == "newton"
        try:
            if steady:
                solver = self.solve_steady(X, resumed=loaded is not None)
                steps, t_final = len(solver.history) - 1, 0.0
                extra = {"steady_solver": "newton", "steady_residual": solver.history[-1][2],
                         "steady_residual_initial": solver.history[0][2],
                         "newton_iterations": solver.newton_iterations,
                         "steady_stagnated": solver.stagnated}
            else:
                ts = self.integrate(X, resume=loaded)
                steps, t_final = ts.getStepNumber(), ts.getTime()
        except SolverError:
            self._write_failed(X)
            raise
        status = self._status(steady, t_final)
        if status == "truncated":
            extra["truncated_by"] = self.stop_reason or "petsc_option"
            if steady:
                extra["truncated_at_pseudo_step"] = self._pseudo_steps
            else:
                extra["truncated_at_s"] = t_final * model.scales.time
                extra["goal_s"] = self.end.t_end * model.scales.time
        if loaded is not None:
            extra["resumed_from_step"] = int(loaded.group("/")["step"])
        if self.accelerator is not None:
            extra["periodic_acceleration"] = {"method": "anderson",
                                              "depth": self.accelerator.depth,
                                              "updates": self.accelerator.updates,
                                              "fallbacks": self.accelerator.fallbacks}
        self.fire(Instant("end", t_final, X, steps))
        record = self.record(X, status, steps, t_final, extra)
        if self.comm.rank == 0:
            for warning in record.warnings:
                log.warning("%s", warning)
        record.extra["wall_time_s"] = time.perf_counter() - wall_start
        return finish(record, self.outdir, self.scene.output.path)

    def _status(self, steady, t_final):
        """The run's status, from the stop criteria alone."""
        if self.stop_reason is not None:
            return "truncated"
        if steady:
            return "steady"
        if self.periodic.reached(self.tracker):
            return "steady" if self.tracker.steady else "periodic"
        return "end_time" if self.end.reached(t_final) else "truncated"

    def outcome(self, status, steps, t_final, extra):
        """The :class:`Outcome` of the run so far (collective only through its caller)."""
        tracker = self.tracker
        return Outcome(status=status, steps=int(steps), t_final=t_final,
                       series=tracker.series_arrays(), cycles_run=tracker.cycles_run,
                       cycle_change=tracker.cycle_change, changes=list(tracker.changes),
                       last_cycle=tracker.last_cycle,
                       phases_per_cycle=max(tracker.phases, 1), extra=extra)

    def _gathered(self, X):
        """(final, cycle average, {phase: state}) in natural order on rank 0 (collective)."""
        model, tracker = self.model, self.tracker
        last = tracker.last_cycle
        average = gather_owned(model, last["average"]) if last is not None else None
        phases = {}
        if last is not None and self.scene.output.every_phase and not tracker.steady:
            phases = {k: gather_owned(model, last["phases"][k]) for k in sorted(last["phases"])}
        return model.grid.gather_fields(X), average, phases

    def record(self, X, status, steps, t_final, extra):
        """The run's :class:`~granpetsc.simulation.record.RunRecord` (collective)."""
        return run_record(self.model, self.outcome(status, steps, t_final, extra),
                          *self._gathered(X))

    def _write_failed(self, X):
        """failed_checkpoint.h5 of the last accepted state (rank 0 writes; collective)."""
        if self.outdir is None:
            return
        model = self.model
        final, average, phases = self._gathered(X)
        if self.comm.rank != 0:
            return
        t = self.tracker.series["t"][-1]
        outcome = self.outcome("truncated", 0, t, {})
        record = RunRecord(model=model.name, ranks=self.comm.size, status="truncated",
                           grains={}, profiles={}, base={}, closure=model.scene.closure.name,
                           grid=model.summary_grid(), failed=True,
                           fields=result_fields(model, outcome, final, average, phases))
        write_result_files(record, self.outdir, self.scene.output.path)
