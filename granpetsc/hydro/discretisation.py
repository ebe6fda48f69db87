"""Finite-volume MAC discretisation of the axisymmetric granular Navier–Stokes equations.

The equations, their terms and the energy-consistency of the discrete operators are documented
in :mod:`granpetsc.hydro.stencil` (compiled, one function per term group); the ghost values, wall
flux rows and algebraic rows in :mod:`granpetsc.hydro.boundaries` (one object per side); the
Jacobian in :mod:`granpetsc.hydro.jacobian`. This module is the app context that PETSc TS/SNES
call: it evaluates the plugins (closure once per residual, on the padded patch; wall fluxes on the
extrapolated wall values) in numpy, then hands plain arrays to the compiled stencil.

Mass is in conservative form on exact annulus volumes, so the grain count is conserved to solver
tolerance; the pressure gradient is taken on the faces where the velocities live, so a discrete
hydrostatic state is an exact steady solution (well balanced). Closures are evaluated on floored
φ, θ while the unknowns themselves stay unfloored.
"""

import numpy as np

from granpetsc.constants import RANDOM_CLOSE_PACKING
from granpetsc.contracts import closure_zero_terms
from granpetsc.grid import PHI, THETA
from granpetsc.hydro import jacobian, stencil
from granpetsc.hydro.boundaries import Boundaries
from granpetsc.hydro.stencil import (K_DUFOUR, K_ETA, K_KAPPA, K_LAMBDA, K_P, K_PHI, K_THETA,
                                     K_ZETA0, K_ZETA_U, NCOEF, TERM_NAMES)
from granpetsc.petsc_options import PETSc

PHI_MAX = RANDOM_CLOSE_PACKING  # the Torquato branch of g0 diverges here
PHI_CEILING = PHI_MAX - 1e-6  # closures are evaluated below it so coefficients stay finite

#: (K column, closure key, index of its scale in RZDiscretisation._scale or None) of every
#: coefficient a closure computes
_COEFFICIENT_KEYS = ((K_P, "p", 0), (K_ETA, "eta", 1), (K_LAMBDA, "lambda_b", 1),
                     (K_KAPPA, "kappa", 1), (K_ZETA0, "zeta0", 2), (K_DUFOUR, "mu_phi", 3),
                     (K_ZETA_U, "zeta_U", None))


class RZDiscretisation:
    """Residual and Jacobian of the r–z model; :meth:`ifunction` and :meth:`ijacobian` are the
    PETSc TS callbacks.

    ``closure`` and ``walls`` are plugin instances in SI units; ``frame_acceleration(t)`` gives
    z_b''(t)/g at scaled time t (0 for a static cell). ``source(t)``, if set, is subtracted from
    the residual (manufactured solutions).
    """

    #: whether u is an unknown whose equation the Jacobian differentiates (not on a 1-D column)
    solves_radial_momentum = True

    def __init__(self, grid, scales, closure, walls, frame_acceleration, phi_floor=1e-8,
                 theta_floor=1e-8):
        self.grid = grid
        self.scales = scales
        self.closure = closure
        self.frame_acceleration = frame_acceleration
        self.phi_floor = float(phi_floor)
        self.theta_floor = float(theta_floor)
        zero = closure_zero_terms(closure)
        self.has_dufour = "mu_phi" not in zero
        self.has_first_order_cooling = "zeta_U" not in zero
        self.boundaries = Boundaries(grid.bounds, walls, scales, self.phi_floor, PHI_CEILING,
                                     self.theta_floor)
        self.walls = walls
        self.r_centre = np.ascontiguousarray(grid.r_centre)
        self.r_east = np.ascontiguousarray(grid.r_east)
        s = scales
        self._scale = np.array([s.pressure, s.viscosity, s.rate, s.heat_flux * s.length, s.theta])
        self._no_term = np.zeros(0)
        shape = (grid.ny + 2, grid.nx + 2)
        self._work = {"P": np.empty(shape + (4,)), "raw": np.empty((grid.ny, grid.nx, 4)),
                      "phi": np.empty(shape), "theta": np.empty(shape)}
        self.source = None
        self.function_evaluations = 0
        self.jacobian_evaluations = 0
        self._last_terms = None
        self._layout = None
        self._derivative_plan = None

    # ------------------------------------------------------------------ closure
    def coefficient_array(self, phi, theta):
        """Closure coefficients in scaled units on floored φ, θ: array (..., NCOEF), K_* indices."""
        return self._pack(*self._floored(phi, theta))

    def _floored(self, phi, theta):
        """(φ clipped to [floor, ceiling], θ ≥ floor in m²/s²): the closure's arguments (NaN
        stays NaN)."""
        return (np.minimum(np.maximum(phi, self.phi_floor), PHI_CEILING),
                np.maximum(theta, self.theta_floor) * self.scales.theta)

    def _pack(self, phic, theta_si):
        """One closure call on floored SI arguments, packed into a scaled K array."""
        k = self.closure.coefficients(phic, theta_si)
        K = np.empty(np.shape(phic) + (NCOEF,))
        none = self._no_term
        stencil.pack_coefficients(
            *(np.ascontiguousarray(k[name], dtype=float)
              for name in ("p", "eta", "lambda_b", "kappa", "zeta0")),
            np.ascontiguousarray(k["mu_phi"], dtype=float) if self.has_dufour else none,
            np.ascontiguousarray(k["zeta_U"], dtype=float) if self.has_first_order_cooling else none,
            np.ascontiguousarray(phic, dtype=float), np.ascontiguousarray(theta_si, dtype=float),
            self._scale, K)
        return K

    def coefficients(self, phi, theta):
        """Closure coefficients in scaled units as a dict (p, eta, lambda_b, kappa, zeta0, and
        mu_phi, zeta_U where the closure has them; phi, theta the floored arguments)."""
        K = self.coefficient_array(phi, theta)
        out = {"p": K[..., K_P], "eta": K[..., K_ETA], "lambda_b": K[..., K_LAMBDA],
               "kappa": K[..., K_KAPPA], "zeta0": K[..., K_ZETA0], "phi": K[..., K_PHI],
               "theta": K[..., K_THETA]}
        if self.has_dufour:
            out["mu_phi"] = K[..., K_DUFOUR] / K[..., K_PHI]
        if self.has_first_order_cooling:
            out["zeta_U"] = K[..., K_ZETA_U]
        return out

    def pressure(self, phi, theta):
        """Scaled pressure p/(ρ_p g d) of scaled φ, θ."""
        return self.coefficient_array(phi, theta)[..., K_P]

    def linearised_coefficients(self, phi, theta, K=None, floored=None):
        """K = :meth:`coefficient_array` (φ, θ) with its pointwise ∂K/∂φ and ∂K/∂θ.

        The closure is pointwise, so no colouring is needed: the derivatives it declares
        (``derivatives()``, keys ``d<key>_dphi``/``d<key>_dtheta``, DESIGN §3) are used as
        they are, the others come from one closure call on the stacked points (φ, θ),
        (φ + h, θ), (φ, θ + h). ``K`` of (φ, θ), when the caller has it, saves a closure call,
        and so does ``floored``, the closure's arguments (:meth:`_floored` of φ, θ), a
        recomputation.
        """
        declared = self._declared_derivatives(phi, theta, K, floored)
        if declared is not None and len(set(declared[2])) == NCOEF:
            return declared[0], declared[1][0], declared[1][1]
        h_phi = jacobian.RELATIVE_STEP * np.maximum(np.abs(phi), 1e-2)
        h_theta = jacobian.RELATIVE_STEP * np.maximum(np.abs(theta), 1e-2)
        stacked = self.coefficient_array(np.stack((phi, phi + h_phi, phi)),
                                         np.stack((theta, theta, theta + h_theta)))
        K = stacked[0]
        d_phi = (stacked[1] - K) / h_phi[..., None]
        d_theta = (stacked[2] - K) / h_theta[..., None]
        if declared is not None:
            for column in declared[2]:
                d_phi[..., column] = declared[1][0][..., column]
                d_theta[..., column] = declared[1][1][..., column]
        return K, d_phi, d_theta

    def _declared_derivatives(self, phi, theta, K=None, floored=None):
        """(K, (∂K/∂φ, ∂K/∂θ), K columns they cover) from the closure's ``derivatives()``, in
        scaled units with the floors' chain rule, or None if the closure declares none. ``K``
        and ``floored`` (:meth:`linearised_coefficients`) of (φ, θ), when the caller has them,
        save their computation."""
        derivatives = getattr(self.closure, "derivatives", None)
        if not callable(derivatives):
            return None
        phic, theta_si = self._floored(phi, theta) if floored is None else floored
        K = self._pack(phic, theta_si) if K is None else K
        d = derivatives(phic, theta_si)
        plan = self._derivative_plan
        if plan is None or plan["keys"] != d.keys() or plan["d_phi_si"].shape[1:] != phic.shape:
            plan = self._derivative_plan = self._plan_derivatives(d.keys(), phic.shape)
        d_phi_si, d_theta_si = plan["d_phi_si"], plan["d_theta_si"]
        for m, (name_phi, name_theta) in enumerate(plan["names"]):
            d_phi_si[m] = d[name_phi]      # (a scalar or a broadcastable array too)
            d_theta_si[m] = d[name_theta]
        d_phi, d_theta = np.empty(K.shape), np.empty(K.shape)
        stencil.pack_derivatives(plan["columns"], d_phi_si, d_theta_si, plan["units"],
                                 np.ascontiguousarray(phi, dtype=float),
                                 np.ascontiguousarray(theta, dtype=float), self.phi_floor,
                                 PHI_CEILING, self.theta_floor, self.scales.theta, K, d_phi, d_theta)
        return K, (d_phi, d_theta), plan["covered"]

    def _plan_derivatives(self, keys, shape):
        """What :meth:`_declared_derivatives` packs for a closure whose ``derivatives()`` has
        ``keys`` on arguments of ``shape``: the K columns, their scales, the key pairs, the
        columns covered (declared or identically zero) and buffers for the SI derivatives."""
        covered, columns, units, names = [K_PHI, K_THETA], [], [], []
        for column, key, scale in _COEFFICIENT_KEYS:
            if column == K_DUFOUR and not self.has_dufour or (
                    column == K_ZETA_U and not self.has_first_order_cooling):
                covered.append(column)      # identically zero
                continue
            if f"d{key}_dphi" not in keys or f"d{key}_dtheta" not in keys:
                continue
            columns.append(column)
            units.append(self._scale[scale] if scale is not None else 1.0)
            names.append((f"d{key}_dphi", f"d{key}_dtheta"))
            covered.append(column)
        return {"keys": set(keys), "columns": np.array(columns, dtype=np.int64),
                "units": np.array(units, dtype=float), "names": names, "covered": covered,
                "d_phi_si": np.empty((len(names),) + shape),
                "d_theta_si": np.empty((len(names),) + shape)}

    def fill_boundaries(self, P):
        """Ghost values beyond the physical boundaries of padded patch ``P`` (in place)."""
        self.boundaries.fill(P)

    # ---------------------------------------------------------------- terms
    def _wall_fluxes(self, t, P, K):
        """({wall: scaled flux into the gas}, {wall: extrapolated (φ, θ, p)}) of the owned walls."""
        flux, values = {}, {}
        for wall in self.boundaries.owned_walls:
            values[wall.name] = wall.values(P, K)
            flux[wall.name] = wall.heat_flux(values[wall.name], t)
        return flux, values

    def _stencil(self, t, P, K):
        """Owned terms array, wall fluxes and wall values of a ghost-filled patch."""
        b = self.boundaries
        T = stencil.new_terms(P)
        flux, values = self._wall_fluxes(t, P, K)
        empty = self._no_term
        stencil.all_terms(P, K, self.r_centre, self.r_east, self.grid.dr, self.grid.dz,
                          b.axis.owned, self.phi_floor, self.frame_acceleration(t),
                          self.has_dufour, self.has_first_order_cooling,
                          flux.get("base", empty), flux.get("lid", empty),
                          flux.get("side", empty), b.wall_owns, T)
        return T, flux, values

    def patch_terms(self, t, P, K=None):
        """Every discrete term of a ghost-filled padded patch ``P`` as a dict of owned arrays.

        Keys: :data:`granpetsc.hydro.stencil.TERM_NAMES`, ``phi``, ``theta``, ``u``, ``v``,
        ``wall_flux`` ({wall: scaled flux into the gas}) and ``<wall>_phi``, ``<wall>_theta``
        (extrapolated wall values) for the walls this block touches.
        """
        K = self.coefficient_array(P[..., PHI], P[..., THETA]) if K is None else K
        T, flux, values = self._stencil(t, P, K)
        return self._terms_dict(P, T, flux, values)

    @staticmethod
    def _terms_dict(P, T, flux, values):
        out = dict(zip(TERM_NAMES, T))
        out.update(phi=P[1:-1, 1:-1, 0], theta=P[1:-1, 1:-1, 1], u=P[1:-1, 1:-1, 2],
                   v=P[1:-1, 1:-1, 3], wall_flux=flux)
        for name, val in values.items():
            out[name + "_phi"], out[name + "_theta"] = val[0], val[1]
        return out

    def terms(self, t, X):
        """Every discrete term on the owned block of global state ``X`` at scaled time ``t``
        (the dict of :meth:`patch_terms`).

        Served from the last residual evaluation when that was at the same (t, X): the
        diagnostics after a step then cost no extra residual.
        """
        P = self.grid.padded_patch(X)
        cached = self._last_terms
        if cached is not None and cached[0] == t and np.array_equal(cached[1], P):
            P, K, T, flux, values = cached[2]
            return self._terms_dict(P, T, flux, values)
        P = P.copy()
        self.fill_boundaries(P)
        return self.patch_terms(t, P)

    # ------------------------------------------------------------- residual
    def residual_arrays(self, t, X, Xdot_owned, out=None):
        """Owned residual (ny, nx, 4) of the implicit form F(t, X, Ẋ) = 0 (into ``out`` if given).

        NaN everywhere when the state is outside the closure's domain (φ ≥ 0.64) or the residual
        is not finite: SNES/TS then reject the step and retry.
        """
        w = self._work
        unfilled = self.grid.padded_patch(X)
        P, raw = w["P"], w["raw"]
        P[...] = unfilled
        raw[...] = unfilled[1:-1, 1:-1]
        b = self.boundaries
        self.fill_boundaries(P)
        stencil.closure_inputs(P, self.phi_floor, PHI_CEILING, self.theta_floor,
                               self.scales.theta, w["phi"], w["theta"])
        K = self._pack(w["phi"], w["theta"])
        T, flux, values = self._stencil(t, P, K)
        F = np.empty(raw.shape) if out is None else out
        stencil.residual_from_terms(T, np.ascontiguousarray(Xdot_owned), raw, b.wall_owns,
                                    PHI_MAX, F)
        if self.source is not None:
            F -= self.source(t)
        self._last_terms = (t, unfilled.copy(), (P.copy(), K, T, flux, values))
        return F

    def positive_step(self, X, Y):
        """SNES line-search pre-check (collective): shorten Newton step ``Y`` (X ← X − λY) per
        cell so that no φ goes below 0 and no θ below a tenth of its value, and take the grains
        a φ clipping adds back from the other cells in proportion, so the step conserves the
        grain count. The fluxes keep φ ≥ 0 in the equations
        (:func:`~granpetsc.hydro.stencil.donor_capped`); this keeps Newton's iterates there too
        (an overshoot into φ < 0 beside an empty cell would otherwise stay: that cell's mass
        balance no longer depends on it)."""
        x = self.grid.owned(X)
        y = Y.getArray().reshape(x.shape)
        volume = self.grid.cell_volumes()
        local = np.empty(3)
        stencil.positive_step(x, y, volume, local)
        comm = self.grid.comm.tompi4py()
        total = local if comm.size == 1 else np.empty(3)
        if comm.size > 1:
            comm.Allreduce(local, total)
        kept, added, clipped = total
        if clipped and kept > added > 0.0:
            stencil.rescale_phi_step(x, y, (kept - added) / kept)
        return True

    def ifunction(self, ts, t, X, Xdot, F):
        """PETSc TS IFunction: F ← F(t, X, Ẋ)."""
        self.function_evaluations += 1
        with F as f:
            self.residual_arrays(t, X, self.grid.owned(Xdot), out=f.reshape(self._work["raw"].shape))

    # ------------------------------------------------------------- Jacobian
    def _jacobian_layout(self):
        """Unknown mask of the padded patch and the local block rows (cells) and block columns
        (their 3×3 neighbours, −1 where there is none) of the matrix (computed once)."""
        if self._layout is not None:
            return self._layout
        g = self.grid
        NY, NX = g.ny + 2, g.nx + 2
        gny, gnx = g.gye - g.gys, g.gxe - g.gxs
        jg = np.arange(g.ys - 1, g.ye + 1)[:, None] * np.ones((1, NX), dtype=int)
        ig = np.ones((NY, 1), dtype=int) * np.arange(g.xs - 1, g.xe + 1)[None, :]
        jl, il = jg - g.gys, ig - g.gxs
        unknown = (jl >= 0) & (jl < gny) & (il >= 0) & (il < gnx)
        J0, I0 = np.meshgrid(np.arange(1, NY - 1), np.arange(1, NX - 1), indexing="ij")
        cols = np.empty((g.ny, g.nx, 9), dtype=PETSc.IntType)
        for nb, (dj, di) in enumerate((dj, di) for dj in (-1, 0, 1) for di in (-1, 0, 1)):
            jj, ii = J0 + dj, I0 + di
            cols[..., nb] = np.where(unknown[jj, ii], jl[jj, ii] * gnx + il[jj, ii], -1)
        rows = (J0 - g.gys + g.ys - 1) * gnx + (I0 - g.gxs + g.xs - 1)
        self._layout = {
            "unknown": np.ascontiguousarray(unknown),
            "cols": np.ascontiguousarray(cols.reshape(-1, 9), dtype=PETSc.IntType),
            "rows": np.ascontiguousarray(rows.reshape(-1, 1), dtype=PETSc.IntType)}
        return self._layout

    def jacobian_blocks(self, t, P0, xdot, shift):
        """dF/dX + shift·dF/dẊ as (ny, nx, 4, 9, 4) blocks [row cell, row comp, neighbour, col comp]
        from the padded patch ``P0`` before the ghost rules (in a buffer the next call reuses)."""
        L = self._jacobian_layout()
        b = self.boundaries
        P = P0.copy()
        self.fill_boundaries(P)
        phi, theta = P[..., PHI], P[..., THETA]
        cached = self._last_terms   # SNES evaluates F at the state it then wants J of
        K = cached[2][1] if cached is not None and np.array_equal(cached[1], P0) else None
        floored = self._work["phi"], self._work["theta"]
        stencil.closure_inputs(P, self.phi_floor, PHI_CEILING, self.theta_floor, self.scales.theta,
                               *floored)
        K, dK_dphi, dK_dtheta = self.linearised_coefficients(phi, theta, K, floored)
        walls = np.zeros((3, 7, max(self.grid.nx, self.grid.ny)))
        for wall in b.owned_walls:
            if wall.zero_flux:   # zero flux derivatives: the kernel reads nothing else
                continue
            lin = wall.linearisation(wall.values(P, K), t)
            walls[wall.code, :, :lin.shape[1]] = lin
        blocks = self._work.get("blocks")
        if blocks is None:   # kept: a fresh array of this size costs its page faults every call
            blocks = self._work["blocks"] = np.empty((self.grid.ny, self.grid.nx, 4, 9, 4))
        jacobian.analytic_blocks(
            np.ascontiguousarray(P0), L["unknown"], K, dK_dphi, dK_dtheta, walls,
            b.owns, b.reflections, self.r_centre, self.r_east, self.grid.dr, self.grid.dz,
            self.phi_floor, self.frame_acceleration(t), self.has_dufour,
            self.has_first_order_cooling, np.ascontiguousarray(xdot), float(shift),
            self.solves_radial_momentum, blocks)
        return blocks

    def ijacobian(self, ts, t, X, Xdot, shift, J, Pmat):
        """PETSc TS IJacobian: J ← dF/dX + shift·dF/dẊ (compiled analytic stencil blocks)."""
        self.jacobian_evaluations += 1
        g = self.grid
        P0 = g.padded_patch(X).copy()
        blocks = self.jacobian_blocks(t, P0, g.owned(Xdot), shift)
        L = self._jacobian_layout()
        # one 4 × (9·4) block row per cell, row-major: exactly the layout of ``blocks``
        Pmat.setValuesBlockedLocalRCV(L["rows"], L["cols"], blocks.reshape(-1, 144),
                                      addv=PETSc.InsertMode.INSERT_VALUES)
        Pmat.assemble()
        if J != Pmat:
            J.assemble()
