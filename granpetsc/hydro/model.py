"""The axisymmetric kinetic-theory model (entry point ``granpetsc.models: kinetic_rz``).

:class:`KineticRZModel` builds the plugins of a scene, the DMDA grid and the discretisation, then
integrates in time with PETSc TS (BDF2 with step adaptivity by default) in the frame of the shaking
cell, tracking grain count, energy budget, phase-resolved and cycle-averaged fields until the
cycle-to-cycle change falls below ``numerics.periodic_tol`` (or ``numerics.cycles`` run out).
Every PETSc option it sets is a default: the scene's ``numerics.petsc`` and the command line win.
"""

import logging
import math
import os
import time

import numpy as np
from petsc4py import PETSc

from granpetsc.config.build import build_closure, build_forcing, build_walls
from granpetsc.contracts import forcing_traits
from granpetsc.diagnostics.cycles import STEADY_WINDOW, CycleTracker
from granpetsc.errors import Interrupted, SolverError
from granpetsc.grid import PHI, THETA, Grid
from granpetsc.hydro import checkpoint
from granpetsc.hydro.discretisation import PHI_MAX, RZDiscretisation
from granpetsc.hydro.hydrostatic import hydrostatic_column
from granpetsc.hydro.output import build_summary, gathered_states, write_outputs
from granpetsc.hydro.periodic import PeriodAccelerator
from granpetsc.hydro.steady import SteadySolver
from granpetsc.hydro.scales import Scales
from granpetsc.io import interrupt
from granpetsc.petsc_options import set_default

log = logging.getLogger("granpetsc.hydro")

STEPS_PER_PERIOD_MIN = 40  # DESIGN §5: dt_max ≤ period/40
STEADY_DT_MAX = 0.25       # √(d/g): static cells march to their steady state in larger steps
STEADY_CHECKPOINT_STEPS = 10  # pseudo-steps of a steady solve between checkpoints
DEFAULT_TS_RTOL = 1e-4
NATURAL_ORDERING_MAX_NR = 16  # radial cells up to which the LU uses the natural ordering
ITERATIVE_MIN_CELLS = 16384   # grids from 64 × 256 up use GMRES + ILU instead of direct LU


class KineticRZModel:
    """r–z granular Navier–Stokes model of one scene on communicator ``comm`` (petsc4py or mpi4py)."""

    name = "kinetic_rz"
    #: the discretisation on :meth:`make_grid`'s grid (a subclass may solve on another grid)
    discretisation_class = RZDiscretisation

    def __init__(self, scene, comm=None):
        if comm is None:
            comm = PETSc.COMM_WORLD
        elif not isinstance(comm, PETSc.Comm):
            comm = PETSc.Comm(comm)
        self.comm = comm
        self.rank = comm.getRank()
        self.scene = scene
        self.forcing = build_forcing(scene)
        self.closure = build_closure(scene)
        self.walls = build_walls(scene, self.forcing)
        g = scene.grains
        self.scales = Scales(diameter=g.diameter, particle_density=g.density)
        s = self.scales
        self.grid = self.make_grid(comm)
        drive = forcing_traits(self.forcing)
        self.period = None if drive.period is None else drive.period / s.time
        periods = drive.periods
        #: Shortest drive period (dimensionless): a modulated drive's carrier bounds the step.
        self.shortest_period = min(periods) / s.time if periods else None
        #: the Anderson accelerator of the last integration (None: plain march or steady solve)
        self.accelerator = None
        #: "ksp+pc" of the last solve
        self.linear_solver = None
        #: OUTDIR of the run in progress (None: no checkpoints, e.g. when a test integrates)
        self._outdir = None
        self._ts = None
        self.disc = self.discretisation_class(
            self.grid, s, self.closure, self.walls, self.frame_acceleration,
            phi_floor=scene.numerics.phi_floor,
            theta_floor=scene.numerics.theta_floor / s.theta)

    def make_grid(self, comm):
        """The scaled grid of the scene's ``numerics.grid`` on ``comm``."""
        nr, nz = self.scene.numerics.grid
        return Grid(comm, nr, nz, self.scene.cell.radius / self.scales.length,
                    self.scene.cell.height / self.scales.length)

    @staticmethod
    def useful_ranks(scene, size):
        """Ranks that make this scene faster: at least ``numerics.min_cells_per_rank`` cells
        each (see :mod:`granpetsc.ranks`)."""
        nr, nz = scene.numerics.grid
        return max(1, min(size, (nr * nz) // scene.numerics.min_cells_per_rank))

    @staticmethod
    def check_resume(scene, path):
        """InputError unless ``path`` is a checkpoint this scene continues (``run --resume``)."""
        checkpoint.check(path, scene)

    # ------------------------------------------------------------------ physics
    def frame_acceleration(self, t):
        """z_b''/g at scaled time t: the shaking-frame body force is −φ(1 + z_b''/g) ẑ."""
        return float(self.forcing.acceleration(t * self.scales.time)) / self.scales.gravity

    def solid_height(self):
        """Scaled solid volume per unit base area, N π d³/6 / (π R²) / d."""
        s = self.scales
        return self.scene.grains.solid_volume / (math.pi * self.scene.cell.radius ** 2) / s.length

    def initial_theta(self):
        """Scaled initial temperature: numerics.initial_temperature, else T* = 1."""
        theta = self.scene.numerics.initial_temperature
        return 1.0 if theta is None else theta / self.scales.theta

    def hydrostatic_state(self, theta=None):
        """Global Vec of the discrete hydrostatic column at uniform θ (at rest, radially uniform).

        A static frame is balanced exactly (effective gravity 1 + z_b''/g, e.g. 0 in free fall);
        a vibrating one starts from the column under plain gravity.
        """
        theta = self.initial_theta() if theta is None else theta
        g = self.grid
        gravity = 1.0 if self.period else 1.0 + self.frame_acceleration(0.0)
        column = hydrostatic_column(theta, g.dz, g.nz, self.solid_height(),
                                    self.disc.pressure, gravity=gravity)
        return g.rest_state(column, theta)

    # ------------------------------------------------------------------- solver
    def set_default_options(self, steady=False):
        """PETSc defaults of this model (lower precedence than scene and command line); with
        ``steady`` those of the steady solve, whose Jacobian is fresh at every Newton iteration
        (the pseudo-step's shift 1/Δτ changes from step to step: a lagged Jacobian stalls it;
        on the PEPT cell at 7 × 30, lag 1 took 24 pseudo-steps where lag 4 took 175).

        Time stepping: BDF2 with error-based step adaptivity, Δt ≤ shortest drive period/40.
        Newton: the error of an inexact Newton solve is about |F|/shift with shift ≈ 1.5/Δt, so
        a relative residual drop of 10·ts_rtol leaves a solution error near 10 % of the step's
        error tolerance, the fraction CVODE uses (measured on the 38.2 Hz scene over 2 cycles:
        the cycle-averaged T* profile moves by 6e-5 relative against snes_rtol 1e-10, with 38 %
        fewer residuals and 47 % fewer Jacobians); hence ``snes_rtol`` = 10·``ts_rtol``. The
        Jacobian is reused for 8 Newton iterations, across steps
        (``snes_lag_jacobian_persists``): a fresh one and its LU cost about six residuals (on
        the 38.2 Hz scene, lag 8 against 4: 11 % more residuals, 42 % fewer Jacobians, 7 % less
        time).
        Linear solves: direct LU of the 4×4-block matrix (MUMPS in parallel) in natural
        ordering, which is banded for the tall narrow grids of the thesis's cells (nested
        dissection above NATURAL_ORDERING_MAX_NR radial cells); from ITERATIVE_MIN_CELLS cells
        GMRES with ILU(1), whose memory grows linearly with the grid where LU's fill does not,
        block Jacobi (ILU(1) of each rank's block) in parallel, and Eisenstat–Walker linear
        tolerances (``snes_ksp_ew``): on 128 × 512 over 15 steps of the 38.2 Hz scene they took
        the linear solves from 2.9 to 1.6 s on 1 rank, and block Jacobi, with fewer GMRES
        iterations and no overlap exchange, 2.6 s a run on 2 ranks against 3.0–3.4 s with
        additive Schwarz (overlap 1): a 1 → 2-rank speed-up of 1.9–2.1 (tools/scaling.py). Every
        choice is a default: -ksp_type, -pc_type ... win.
        """
        dt_max = (self.shortest_period / STEPS_PER_PERIOD_MIN) if self.period else STEADY_DT_MAX
        options = PETSc.Options()
        ts_rtol = options.getReal("ts_rtol", DEFAULT_TS_RTOL)
        defaults = {
            "ts_type": "bdf", "ts_bdf_order": 2, "ts_adapt_type": "basic",
            "ts_adapt_dt_max": dt_max, "ts_rtol": DEFAULT_TS_RTOL, "ts_atol": 1e-6,
            "ts_max_snes_failures": -1, "ts_max_reject": 100,
            "snes_type": "newtonls", "snes_linesearch_type": "bt",
            "snes_rtol": min(10.0 * ts_rtol, 1e-2), "snes_atol": 1e-9, "snes_stol": 1e-14, "snes_max_it": 25,
            "snes_lag_jacobian": 8, "snes_lag_jacobian_persists": True,
            "snes_force_iteration": True,
            "ksp_type": "preonly", "pc_type": "lu",
        }
        if steady:
            defaults["snes_lag_jacobian"] = 1
        if self.grid.nr * self.grid.nz >= ITERATIVE_MIN_CELLS:
            # large grids: restarted GMRES with Eisenstat–Walker tolerances, ILU(1) (per rank's
            # block in parallel)
            defaults.update({"ksp_type": "gmres", "ksp_gmres_restart": 60, "ksp_rtol": 1e-3,
                             "ksp_max_it": 300, "snes_ksp_ew": True})
            if self.comm.getSize() > 1:
                defaults.update({"pc_type": "bjacobi", "sub_pc_type": "ilu",
                                 "sub_pc_factor_levels": 1})
            else:
                defaults.update({"pc_type": "ilu", "pc_factor_levels": 1})
        elif self.comm.getSize() > 1:
            defaults["pc_factor_mat_solver_type"] = "mumps"
        else:  # natural ordering is banded, hence near-optimal, for narrow grids
            defaults["pc_factor_mat_ordering_type"] = (
                "natural" if self.grid.nr <= NATURAL_ORDERING_MAX_NR else "nd")
        self._own_defaults = [key for key, value in defaults.items() if set_default(key, value)]
        return dt_max

    def make_ts(self, t_end, dt0=None, post_step=None):
        """A configured PETSc TS integrating the discretisation from t = 0 to ``t_end`` (scaled)."""
        dt_max = self.set_default_options()
        ts = PETSc.TS().create(self.comm)
        ts.setDM(self.grid.da)
        ts.setProblemType(PETSc.TS.ProblemType.NONLINEAR)
        ts.setIFunction(self.disc.ifunction, self.grid.da.createGlobalVec())
        jacobian = self.grid.jacobian_matrix()
        ts.setIJacobian(self.disc.ijacobian, jacobian, jacobian)
        ts.setTime(0.0)
        ts.setTimeStep(dt0 if dt0 is not None else 0.1 * dt_max)
        ts.setMaxTime(t_end)
        ts.setMaxSteps(10 ** 9)
        ts.setExactFinalTime(PETSc.TS.ExactFinalTime.MATCHSTEP)
        if post_step is not None:
            ts.setPostStep(post_step)
        ts.setFromOptions()
        self._clear_own_defaults()
        ts.getSNES().setLineSearchPreCheck(self.disc.positive_step)
        ksp = ts.getSNES().getKSP()
        self.linear_solver = f"{ksp.getType()}+{ksp.getPC().getType()}"
        return ts

    def _clear_own_defaults(self):
        """Remove the defaults this model set (read by now): none leaks into the next model."""
        options = PETSc.Options()
        for key in self._own_defaults:
            options.delValue(key)

    def integrate(self, X, t_end, dt0=None, tracker=None, resume=None):
        """Advance global Vec ``X`` in place to scaled time ``t_end``; returns the (last) TS.

        Without ``tracker``: one TS.solve from t = 0. With ``tracker`` (a :class:`CycleTracker`,
        which records the run after every step and may stop it) the run is integrated segment by
        segment, one drive cycle (an averaging window of a static cell) each, every segment by a
        fresh TS that starts from the segment's start state, time, step number and the step size
        the previous one proposed: the end of a segment is then a restart point that a checkpoint
        (:mod:`granpetsc.hydro.checkpoint`, written at every segment end) captures completely, so
        a resumed run repeats the uninterrupted one exactly. ``resume`` is the
        :class:`~granpetsc.hydro.checkpoint.Loaded` checkpoint to continue from (``X`` already
        holds its state). A driven cell with ``numerics.periodic_acceleration: anderson``
        replaces each cycle-end state by its Anderson extrapolation
        (:class:`granpetsc.hydro.periodic.PeriodAccelerator`).
        Raises :class:`SolverError` if PETSc gives up.
        """
        if tracker is None:
            ts = self.make_ts(t_end, dt0)
            self._solve(ts, X, None)
            return ts
        self.accelerator = None
        if self.period and self.scene.numerics.periodic_acceleration == "anderson":
            self.accelerator = PeriodAccelerator(self.grid, theta_floor=self.disc.theta_floor)
        if resume is None:
            t, step, dt = 0.0, 0, dt0
        else:
            a = resume.group("/")
            t, step, dt = float(a["t"]), int(a["step"]), float(a["dt"])
            tracker.newton_offset = int(a["newton_iterations"])
            if self.accelerator is not None:
                self.accelerator.load(resume)
        length = tracker.period
        while True:
            ts = self.make_ts(t_end, dt, self._post_step)
            t_stop = ts.getMaxTime()   # t_end, or an earlier -ts_max_time
            ts.setTime(t)
            ts.setStepNumber(step)
            if resume is None and step == 0:
                tracker.start(ts, X)
                if self.accelerator is not None:
                    self.accelerator.start(X)
            self._ts = ts
            if tracker.periodic or t >= t_stop * (1.0 - 1e-12):  # resumed from a run's end
                return ts
            segment = int(math.floor(t / length * (1.0 + 1e-12) + 1e-9))
            ts.setMaxTime(min((segment + 1) * length, t_stop))
            self._solve(ts, X, tracker)
            t, step, dt = ts.getTime(), ts.getStepNumber(), ts.getTimeStep()
            done = (ts.getConvergedReason() != PETSc.TS.ConvergedReason.CONVERGED_TIME
                    or t >= t_stop * (1.0 - 1e-12))
            if self.accelerator is not None and not done and not tracker.periodic:
                if self.accelerator.update(X):
                    tracker.restart(ts, X)
            tracker.newton_offset += ts.getSNESIterations()
            self.write_checkpoint(X, t, step, dt, "cycle_end")
            if done or tracker.periodic:
                return ts
            ts.destroy()

    def _post_step(self, ts):
        """TS post-step: the tracker's bookkeeping, then (collectively) a pending SIGINT/SIGTERM
        (raises :class:`~granpetsc.errors.Interrupted`) and the wall-clock checkpoint."""
        self.tracker.post_step(ts)
        if self._outdir is None:
            return
        interrupt.check(self._mpi)
        interval = self.scene.output.checkpoint_interval_s
        if interval is not None:
            due = time.monotonic() - self._last_checkpoint >= interval
            if self._mpi.size > 1:
                due = self._mpi.bcast(due, root=0)
            if due:
                self.write_checkpoint(ts.getSolution(), ts.getTime(), ts.getStepNumber(),
                                      ts.getTimeStep(), "interval",
                                      self.tracker.newton_offset + ts.getSNESIterations())

    def write_checkpoint(self, X, t, step, dt, reason, newton_iterations=None):
        """OUTDIR/checkpoint.h5 of state ``X`` at scaled time ``t`` (collective; no-op outside
        :meth:`run`)."""
        if self._outdir is None:
            return None
        path = os.path.join(self._outdir, checkpoint.CHECKPOINT)
        its = self.tracker.newton_offset if newton_iterations is None else newton_iterations
        length = self.tracker.period
        segment = int(math.floor(t / length * (1.0 + 1e-12) + 1e-9)) if length else 0
        checkpoint.write(path, self, X, t, step, dt, its, segment, reason)
        self._last_checkpoint = time.monotonic()
        return path

    def _solve(self, ts, X, tracker):
        """One TS.solve; SolverError with what, where and when if PETSc gives up."""
        try:
            ts.solve(X)
        except PETSc.Error as exc:
            reason = _reason_name(ts.getConvergedReason())
            raise SolverError(self._failure_message(
                ts, X, f"{reason}, PETSc error code {getattr(exc, 'ierr', '?')}")) from exc
        reason = ts.getConvergedReason()
        if reason < 0:
            what = _reason_name(reason)
            if tracker is not None and tracker.collapsed:
                what = f"the time step collapsed below {ts.getTimeStep() * self.scales.time:.2g} s"
            raise SolverError(self._failure_message(ts, X, what))

    def _failure_message(self, ts, X, what):
        s = self.scales
        fields = self.grid.gather_fields(X)
        where = ""
        if fields is not None:
            phi, theta = fields[..., PHI], fields[..., THETA]
            jmax, imax = np.unravel_index(np.nanargmax(phi), phi.shape)
            jmin, imin = np.unravel_index(np.nanargmin(theta), theta.shape)
            r, z = self.grid.global_r(), self.grid.global_z()
            where = (f" Last accepted state: max φ = {phi[jmax, imax]:.4g} at r* = {r[imax]:.3g}, "
                     f"z* = {z[jmax]:.3g}; min T* = {theta[jmin, imin]:.4g} at r* = {r[imin]:.3g}, "
                     f"z* = {z[jmin]:.3g}.")
            if phi[jmax, imax] > PHI_MAX - 0.01:
                where += (" The bed reaches random close packing (φ = 0.64), where the closure "
                          "diverges: use fewer grains (grains.count) or a taller cell (cell.height).")
        where = self.comm.tompi4py().bcast(where, root=0)
        t = ts.getTime()
        return (f"the time integration stopped ({what}) at t = {t * s.time:.6g} s "
                f"(t* = {t:.6g}) after {ts.getStepNumber()} steps, last dt = "
                f"{ts.getTimeStep() * s.time:.3g} s.{where} Try a finer numerics.grid, a smaller "
                f"-ts_adapt_dt_max, a larger numerics.theta_floor, or a gentler drive.")

    def solve_steady(self, X, tracker, resumed=False):
        """Solve the steady equations from ``X`` in place (:class:`SteadySolver`); the tracker
        records every pseudo-step and then the steady state. Returns the solver.

        In a run (:meth:`run`) the state is checkpointed every :data:`STEADY_CHECKPOINT_STEPS`
        pseudo-steps (and every ``output.checkpoint_interval_s``); a pending signal is taken
        after a pseudo-step. ``resumed``: ``X`` and the tracker come from a checkpoint, whose
        pseudo-step count the numbering continues; the solve itself starts afresh from ``X``.
        """
        self.set_default_options(steady=True)
        solver = SteadySolver(self, dt0=STEADY_DT_MAX)
        first = self._pseudo_steps if resumed else 0
        if not resumed:
            tracker.record_pseudo_step(0, 0.0, 0, X)

        def on_step(k, x):
            _, dtau, residual, its = solver.history[-1]
            self._pseudo_steps = first + k
            tracker.record_pseudo_step(first + k, dtau, its, x)
            if self.rank == 0:
                log.log(logging.INFO if k % 10 == 0 else logging.DEBUG,
                        "pseudo-step %d  dτ* = %.3g  steady residual %.3e  Newton its %d",
                        first + k, dtau, residual, its)
            if self._outdir is None:
                return
            self._X = x
            interrupt.check(self._mpi)
            interval = self.scene.output.checkpoint_interval_s
            due = k % STEADY_CHECKPOINT_STEPS == 0
            if interval is not None and not due:
                due = time.monotonic() - self._last_checkpoint >= interval
                if self._mpi.size > 1:
                    due = self._mpi.bcast(due, root=0)
            if due:
                self.write_checkpoint(x, 0.0, first + k, 0.0, "pseudo_step")

        try:
            solver.solve(X, on_step=on_step)
        finally:
            self._clear_own_defaults()
        tracker.close_steady(X)
        self.write_checkpoint(X, 0.0, self._pseudo_steps, 0.0, "steady")
        return solver

    # ---------------------------------------------------------------------- run
    def run(self, outdir, resume=None):
        """Run the scene, write ``outdir``/result.h5 (+ .xdmf); return the summary dict.

        ``outdir``/checkpoint.h5 is written at the end of every drive cycle (every averaging
        window of a static cell, every :data:`STEADY_CHECKPOINT_STEPS` pseudo-steps of a steady
        solve), every ``output.checkpoint_interval_s`` of wall time if set, and on SIGINT/SIGTERM,
        which then raise :class:`~granpetsc.errors.Interrupted` with ``state_path`` and
        ``time_s`` set (the run is integrated inside :func:`granpetsc.io.interrupt.deferred`;
        the signal is taken collectively after a step). ``resume``: the path of a checkpoint of
        this scene to continue from (``granpetsc run --resume``).
        """
        with interrupt.deferred():
            try:
                return self._run(outdir, resume)
            except Interrupted as exc:
                X, t, step, dt, its = self._live_state()
                exc.state_path = self.write_checkpoint(X, t, step, dt, "signal", its)
                exc.time_s = t * self.scales.time
                if self.rank == 0:
                    log.info("interrupted by %s at t = %.6g s (step %d): state written to %s",
                             exc.signal_name, exc.time_s, step, exc.state_path)
                raise

    def _live_state(self):
        """(X, t, step, dt, Newton iterations) of the time stepper or steady solve now."""
        ts = self._ts
        if ts is None:
            return self._X, 0.0, self._pseudo_steps, 0.0, self.tracker.newton_offset
        return (ts.getSolution(), ts.getTime(), ts.getStepNumber(), ts.getTimeStep(),
                self.tracker.newton_offset + ts.getSNESIterations())

    def _run(self, outdir, resume):
        scene = self.scene
        num = scene.numerics
        wall_start = time.perf_counter()
        self._outdir = outdir
        self._mpi = self.comm.tompi4py()
        self._last_checkpoint = time.monotonic()
        self._ts = None
        self._pseudo_steps = 0
        self.scene_sha256 = checkpoint.scene_hash(scene)
        X = self._X = self.hydrostatic_state()
        if num.end_time is not None:
            t_end = num.end_time / self.scales.time
        elif self.period:
            t_end = num.cycles * self.period
        else:  # a static cell runs until steady (windows of √(d/g)), at most 10 windows a cycle
            t_end = 10.0 * num.cycles * STEADY_WINDOW
        tracker = self.tracker = CycleTracker(self, t_end)
        loaded = None
        if resume is not None:
            loaded = checkpoint.read(resume, self)
            with X as a:
                a.reshape(self.grid.ny, self.grid.nx, 4)[...] = loaded.owned("state")
            tracker.load(loaded)
            attrs = loaded.group("/")
            self._pseudo_steps = int(attrs["step"])
            self.disc.function_evaluations = int(attrs["function_evaluations"])
            self.disc.jacobian_evaluations = int(attrs["jacobian_evaluations"])
            if self.rank == 0:
                log.info("resumed from %s at t = %.6g s (step %d, %s)", resume, attrs["t_s"],
                         attrs["step"], "exact: a cycle end" if attrs.get("exact_resume")
                         else f"written at a {attrs.get('reason')}: the BDF history restarts")
        steady = None
        truncated = False
        try:
            if self.period is None and num.end_time is None and num.steady_solver == "newton":
                steady = self.solve_steady(X, tracker, resumed=loaded is not None)
                steps, t_final = len(steady.history) - 1, 0.0
            else:
                ts = self.integrate(X, t_end, tracker=tracker, resume=loaded)
                steps, t_final = ts.getStepNumber(), ts.getTime()
                truncated = not tracker.periodic and t_final < t_end * (1.0 - 1e-12)
        except SolverError:
            write_outputs(self, outdir, tracker, *gathered_states(self, tracker, X), failed=True)
            raise
        final, average = gathered_states(self, tracker, X)
        summary = build_summary(self, tracker, steps, t_final, final, average)
        if steady is not None:
            summary["steady_solver"] = "newton"
            summary["steady_residual"] = steady.history[-1][2]
            summary["steady_residual_initial"] = steady.history[0][2]
            summary["newton_iterations"] = steady.newton_iterations
            summary["steady_stagnated"] = steady.stagnated
        if truncated:   # a PETSc option (-ts_max_steps, -ts_max_time) ended the run early
            summary["status"] = "truncated"
            summary["truncated_at_s"] = t_final * self.scales.time
            summary["goal_s"] = t_end * self.scales.time
        summary["jacobian_evaluations"] = int(self.disc.jacobian_evaluations)
        summary["linear_solver"] = self.linear_solver
        if resume is not None:
            summary["resumed_from_step"] = int(loaded.group("/")["step"])
        if self.accelerator is not None:
            summary["periodic_acceleration"] = {"method": "anderson",
                                                "depth": self.accelerator.depth,
                                                "updates": self.accelerator.updates,
                                                "fallbacks": self.accelerator.fallbacks}
        if self.rank == 0:
            for warning in summary["warnings"]:
                log.warning("%s", warning)
        summary["wall_time_s"] = time.perf_counter() - wall_start
        write_outputs(self, outdir, tracker, final, average, failed=False)
        return summary


def _reason_name(reason):
    for name in dir(PETSc.TS.ConvergedReason):
        if not name.startswith("_") and getattr(PETSc.TS.ConvergedReason, name) == reason:
            return name
    return f"reason {reason}"
