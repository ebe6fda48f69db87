"""The axisymmetric kinetic-theory model (entry point ``granpetsc.models: kinetic_rz``).

:class:`KineticRZModel` is the physics and its PETSc objects: it builds the plugins of a scene,
the DMDA grid and the discretisation (residual, analytic Jacobian), the initial state and a
configured PETSc TS (BDF2 with step adaptivity by default) in the frame of the shaking cell;
:mod:`granpetsc.hydro.output` says what a state means. A run (time loop, stop criteria,
callbacks, checkpoints, outputs) is a :class:`granpetsc.simulation.continuum.ContinuumSimulation`,
which :meth:`KineticRZModel.run` makes. Every PETSc option the model sets is a default: the
scene's ``numerics.petsc`` and the command line win.
"""

import math

import numpy as np

from granpetsc.config.build import build_closure, build_forcing, build_walls
from granpetsc.contracts import forcing_traits
from granpetsc.errors import SolverError
from granpetsc.grid import PHI, THETA, Grid
from granpetsc.hydro import checkpoint
from granpetsc.hydro.discretisation import PHI_MAX, RZDiscretisation
from granpetsc.hydro.hydrostatic import hydrostatic_column
from granpetsc.hydro.scales import Scales
from granpetsc.petsc_options import PETSc, set_default

STEPS_PER_PERIOD_MIN = 40  # DESIGN §5: dt_max ≤ period/40
STEADY_DT_MAX = 0.25       # √(d/g): static cells march to their steady state in larger steps
DEFAULT_TS_RTOL = 1e-4
NATURAL_ORDERING_MAX_NR = 16  # radial cells up to which the LU uses the natural ordering
ITERATIVE_MIN_CELLS = 16384   # grids from 64 × 256 up use GMRES + ILU instead of direct LU


class KineticRZModel:
    """r–z granular Navier–Stokes model of one scene on communicator ``comm`` (petsc4py or mpi4py)."""

    name = "kinetic_rz"
    #: the discretisation on :meth:`make_grid`'s grid (a subclass may solve on another grid)
    discretisation_class = RZDiscretisation
    #: the model's own constant summary keys (none)
    summary_extra = {}
    #: its runs honour numerics.wall_time_limit_s (:mod:`granpetsc.simulation.stop`)
    wall_time_limit = True
    #: honours output.checkpoint_interval_s (the Simulation's checkpoint schedule)
    checkpoint_interval = True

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
        #: "ksp+pc" of the last solve
        self.linear_solver = None
        #: the Simulation of the last :meth:`run`
        self.simulation = None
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
                                    self.disc.pressure, gravity=gravity, report=self.rank == 0)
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
        self.clear_own_defaults()
        ts.getSNES().setLineSearchPreCheck(self.disc.positive_step)
        ksp = ts.getSNES().getKSP()
        self.linear_solver = f"{ksp.getType()}+{ksp.getPC().getType()}"
        return ts

    def clear_own_defaults(self):
        """Remove the defaults this model set (read by now): none leaks into the next model."""
        options = PETSc.Options()
        for key in self._own_defaults:
            options.delValue(key)

    def integrate(self, X, t_end, dt0=None):
        """Advance global Vec ``X`` in place from t = 0 to scaled time ``t_end`` by one TS solve
        (no tracking, no stop criteria: a run is a :class:`ContinuumSimulation`); returns the TS.
        Raises :class:`SolverError` if PETSc gives up."""
        ts = self.make_ts(t_end, dt0)
        self.solve_ts(ts, X)
        return ts

    def solve_ts(self, ts, X, collapsed=None):
        """``ts.solve(X)``; :class:`SolverError` with what, where and when if PETSc gives up
        (``collapsed()`` True: because the time step collapsed)."""
        try:
            ts.solve(X)
        except PETSc.Error as exc:
            reason = _reason_name(ts.getConvergedReason())
            raise SolverError(self._failure_message(
                ts, X, f"{reason}, PETSc error code {getattr(exc, 'ierr', '?')}")) from exc
        reason = ts.getConvergedReason()
        if reason < 0:
            what = _reason_name(reason)
            if collapsed is not None and collapsed():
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

    # ---------------------------------------------------------------------- run
    def summary_grid(self):
        """The summary's ``grid``: [nr, nz]."""
        return [self.grid.nr, self.grid.nz]

    def run(self, outdir, resume=None):
        """Run the scene by a :class:`~granpetsc.simulation.continuum.ContinuumSimulation` (kept
        as :attr:`simulation`), which writes ``outdir``'s result files; returns the summary.
        ``resume``: the path of a checkpoint of this scene to continue from."""
        from granpetsc.simulation.continuum import ContinuumSimulation

        self.simulation = ContinuumSimulation(self, outdir, resume)
        return self.simulation.run()


def _reason_name(reason):
    for name in dir(PETSc.TS.ConvergedReason):
        if not name.startswith("_") and getattr(PETSc.TS.ConvergedReason, name) == reason:
            return name
    return f"reason {reason}"
