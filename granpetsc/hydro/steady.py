"""Steady scenes solved, not marched: pseudo-transient continuation into Newton on F(X, 0) = 0.

A static cell (no drive period; a vibrating base enters as a Richman wall) has a steady state
F(X, Ẋ = 0) = 0. That system is singular on its own: with zero-flux walls the mass equation
∇·(φu) = 0 holds for every grain count, so the steady equations leave the total mass free.
Pseudo-transient continuation (Kelley & Keyes 1998, SIAM J. Numer. Anal. 35, 508) closes it by
the grain count: each pseudo-step solves

    (X − X_k)/Δτ_k ⊙ M + F(X, 0) = 0,        M = dF/dẊ (the model's inertia),

whose mass rows (φ − φ_k)/Δτ + ∇·(φu) = 0 sum to zero over the cell, so every step conserves
the grain count while fixing the singular direction (to the Newton tolerance; each pseudo-step
then restores the count exactly by scaling φ, :meth:`SteadySolver.hold_solid_volume`). Δτ grows by switched evolution
relaxation with a growth bias, Δτ_{k+1} = Δτ_k · 1.5‖F_k‖/‖F_{k+1}‖ (at most ×10, at least ×0.1
per step, up to ``MAX_PSEUDO_STEP``); far from the solution the steps are small (a time march
that reaches Newton's basin), near it Δτ → ∞ and the steps are Newton steps of the steady
equations. The sequence stops when the steady residual ‖F(X, 0)‖₂ is at most 1e-8 of its
initial value and the last pseudo-step changed X by at most 1e-9 (max norm, relative): the
residual alone does not bound the error of this near-singular system (on the PEPT column 2 × 60,
lid 60 d, the residual test alone stopped with T0* 6e-7 from the steady state, and with a tighter
Newton, snes_rtol 1e-12, at a residual of 3e-9 with T0* 1.5e-6 from it; with both tests the
residual ends at 6e-15).
A pseudo-step that more than doubles the residual is retried with a quarter of Δτ. Where the
floors of a dilute top (φ, θ ≥ their floors) keep Newton from going below that, a residual that
has stopped falling for 30 pseudo-steps ends the solve as steady if it is below 1e-6 of its
initial value (``steady_stagnated`` in the summary), as a stall (exit 3)
otherwise. Each Newton iteration takes a fresh Jacobian (the shift 1/Δτ changes every step).
On the PEPT column (2 × 120, lid 60 d) this takes 12 pseudo-steps and 29 Newton iterations
(measured 2026-12-19) and ends at a residual of 3e-14.
"""

import logging
import math

import numpy as np

from granpetsc.errors import SolverError
from granpetsc.grid import COMPONENTS, PHI
from granpetsc.petsc_options import PETSc

log = logging.getLogger("granpetsc.progress")

STEADY_RTOL = 1e-8         # ‖F(X, 0)‖ relative to its initial value ...
STEADY_ATOL = 1e-12        # ... or absolute (scaled units, per unknown, root mean square)
STEADY_CHANGE_RTOL = 1e-9  # and the last pseudo-step changed X by at most this (max norm, relative)
MAX_PSEUDO_STEPS = 2000
MAX_PSEUDO_STEP = 1e12     # √(d/g): Δτ cap (Newton on the steady equations)
MAX_RETRIES = 12           # failed pseudo-steps in a row (each quarters Δτ) before giving up
SER_GROWTH = 1.5           # bias of the switched-evolution-relaxation step growth
REJECT_GROWTH = 2.0        # a pseudo-step that more than doubles ‖F(X, 0)‖ is retried smaller
STAGNATION_STEPS = 30      # pseudo-steps without a 1 % gain ...
STAGNATION_GAIN = 0.01
STAGNATION_RTOL = 1e-6     # ... end the solve as steady below this relative residual, else fail


class SteadySolver:
    """Pseudo-transient continuation of :class:`granpetsc.hydro.model.KineticRZModel`'s residual.

    ``dt0`` is the first pseudo-step (scaled time). Newton options (``-snes_*``) apply.
    """

    def __init__(self, model, dt0):
        self.model = model
        self.disc = model.disc
        self.grid = model.grid
        self.dt0 = float(dt0)
        self.history = []       # (pseudo-step, Δτ, ‖F(X,0)‖, Newton iterations)
        self.newton_iterations = 0
        #: True when the residual stopped falling below STAGNATION_RTOL (not below the target)
        self.stagnated = False
        self._xk = self.grid.da.createGlobalVec()
        self._xdot = self.grid.da.createGlobalVec()
        self._zero = self.grid.da.createGlobalVec()
        self._zero.set(0.0)
        #: F(X, 0) of :meth:`steady_residual` and the state it is of: a pseudo-step's first
        #: residual, at X = X_k (Ẋ = 0), is that one (taken, not evaluated again)
        self._steady_F = self.grid.da.createGlobalVec()
        self._steady_at = self.grid.da.createGlobalVec()
        self._steady_at.set(math.nan)
        self._dtau = self.dt0

    # ---------------------------------------------------------------- callbacks
    def _set_xdot(self, X):
        X.copy(self._xdot)
        self._xdot.axpy(-1.0, self._xk)
        self._xdot.scale(1.0 / self._dtau)

    def function(self, snes, X, G):
        """SNES function of one pseudo-step: F(X, (X − X_k)/Δτ); at X = X_k the steady residual
        (collective)."""
        if X.equal(self._xk) and X.equal(self._steady_at):
            self._steady_F.copy(G)
            return
        self._set_xdot(X)
        self.disc.ifunction(None, 0.0, X, self._xdot, G)

    def jacobian(self, snes, X, J, P):
        """SNES Jacobian of one pseudo-step: dF/dX + (1/Δτ) dF/dẊ."""
        self._set_xdot(X)
        self.disc.ijacobian(None, 0.0, X, self._xdot, 1.0 / self._dtau, J, P)

    def solid_volume(self, X):
        """Σ φ V over the cell (scaled), identical on every rank."""
        phi = self.grid.owned(X)[..., PHI]
        return self.grid.sum(float(np.sum(phi * self.grid.cell_volumes())))

    def hold_solid_volume(self, X, target):
        """Scale φ to hold the solid volume ``target``: a pseudo-step conserves it only to its
        Newton tolerance (the differenced Jacobian's mass rows sum to zero to ~1e-8, not
        exactly), and the grain count is what closes the steady system (module docstring).
        The correction is the step's mass error, ~1e-11 relative."""
        volume = self.solid_volume(X)
        if volume > 0.0:
            g = self.grid
            with X as x:
                x.reshape(g.ny, g.nx, -1)[..., PHI] *= target / volume

    def steady_residual(self, X):
        """‖F(X, 0)‖₂ (kept, with F, for the next pseudo-step from ``X``)."""
        self.disc.ifunction(None, 0.0, X, self._zero, self._steady_F)
        X.copy(self._steady_at)
        return self._steady_F.norm()

    # -------------------------------------------------------------------- solve
    def solve(self, X, on_step=None):
        """Drive global Vec ``X`` in place to the steady state; returns ‖F(X, 0)‖₂.

        ``on_step(k, X)`` is called after every accepted pseudo-step; a true return value ends
        the solve there (the Simulation's wall-clock limit). Raises
        :class:`SolverError` (what stalled, where) when the residual stops falling.
        """
        snes = PETSc.SNES().create(self.grid.comm)
        snes.setDM(self.grid.da)
        G = self.grid.da.createGlobalVec()
        J = self.grid.jacobian_matrix()
        snes.setFunction(self.function, G)
        snes.setJacobian(self.jacobian, J, J)
        snes.setFromOptions()
        snes.setLineSearchPreCheck(self.disc.positive_step)
        ksp = snes.getKSP()
        self.model.linear_solver = f"{ksp.getType()}+{ksp.getPC().getType()}"
        n = X.getSize()
        r0 = self.steady_residual(X)
        grains = self.solid_volume(X)
        target = max(STEADY_RTOL * r0, STEADY_ATOL * math.sqrt(n))
        r = r0
        change = math.inf
        self.history.append((0, 0.0, r0, 0))
        retries = 0
        step = 0
        best, best_step = r0, 0
        while r > target or change > STEADY_CHANGE_RTOL:
            if step >= MAX_PSEUDO_STEPS:
                raise SolverError(self._stall_message(X, r, r0, target, "ran out of pseudo-steps"))
            X.copy(self._xk)
            try:
                snes.solve(None, X)
                ok = snes.getConvergedReason() > 0
            except PETSc.Error:
                ok = False
            if ok:
                self.hold_solid_volume(X, grains)
            r_new = self.steady_residual(X) if ok else math.inf
            if not ok or not math.isfinite(r_new) or r_new > REJECT_GROWTH * r:
                self._xk.copy(X)
                retries += 1
                self._dtau *= 0.25
                if retries > MAX_RETRIES:
                    raise SolverError(self._stall_message(
                        X, r, r0, target, f"Newton failed {retries} times in a row"))
                continue
            self._xk.axpy(-1.0, X)
            change = self._xk.norm(PETSc.NormType.INFINITY) / max(
                X.norm(PETSc.NormType.INFINITY), 1e-300)
            retries = 0
            step += 1
            its = snes.getIterationNumber()
            self.newton_iterations += its
            self.history.append((step, self._dtau, r_new, its))
            growth = min(max(SER_GROWTH * r / r_new, 0.1), 10.0)
            self._dtau = min(self._dtau * growth, MAX_PSEUDO_STEP)
            r = r_new
            if on_step is not None and on_step(step, X):
                break
            if r < (1.0 - STAGNATION_GAIN) * best:
                best, best_step = r, step
            elif step - best_step >= STAGNATION_STEPS:
                if r <= STAGNATION_RTOL * r0:  # as steady as the floors of the dilute top allow
                    self.stagnated = True
                    break
                raise SolverError(self._stall_message(
                    X, r, r0, target, f"no progress in {STAGNATION_STEPS} pseudo-steps"))
        for obj in (snes, G, J):
            obj.destroy()
        return r

    def _stall_message(self, X, r, r0, target, what):
        F = self.disc.residual_arrays(0.0, X, self.grid.owned(self._zero))
        j, i, c = np.unravel_index(int(np.argmax(np.abs(F))), F.shape)
        local = (float(np.abs(F).max()), self.grid.r_centre[i + 1], self.grid.z_centre[j + 1],
                 COMPONENTS[c])
        worst = max(self.grid.comm.tompi4py().allgather(local))
        return (f"the steady solve stalled ({what}) after {len(self.history) - 1} pseudo-steps: "
                f"steady residual {r:.3g} (initial {r0:.3g}, target {target:.3g}); the largest "
                f"residual, {worst[0]:.3g}, is in the {worst[3]} equation at r* = {worst[1]:.3g}, "
                f"z* = {worst[2]:.3g}. Try numerics.steady_solver: march, a finer numerics.grid, "
                f"or a hotter numerics.initial_temperature.")
