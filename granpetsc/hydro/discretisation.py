"""Finite-volume MAC discretisation of the axisymmetric granular Navier–Stokes equations.

Scaled units (see :mod:`granpetsc.hydro.scales`), ρ = φ, in the frame of the shaking cell
(closures.md §2, thesis Eq. 3.1–3.3 with the 3/2 factor restored):

    ∂φ/∂t + (1/r)∂(rφu)/∂r + ∂(φv)/∂z = 0
    φ(∂u/∂t + u·∇u) = −∂p/∂r + (∇·τ)_r
    φ(∂v/∂t + u·∇v) = −∂p/∂z + (∇·τ)_z − φ(1 + z_b''(t)/g)
    (3/2)φ(∂θ/∂t + u·∇θ) = −∇·q − p∇·u + Φ_v − (3/2)φθ(ζ0 + ζ_U ∇·u)

with τ = 2η S̊ + λ_b(∇·u)I, (∇·τ)_r = (1/r)∂(rτ_rr)/∂r + ∂τ_rz/∂z − τ_θθ/r,
(∇·τ)_z = (1/r)∂(rτ_rz)/∂r + ∂τ_zz/∂z, q = −κ∇θ − μ_φ∇φ and
Φ_v = 2η[(∂_r u)² + (u/r)² + (∂_z v)² + ½(∂_z u + ∂_r v)² − ⅓(∇·u)²] + λ_b(∇·u)².

Mass is in conservative form on exact annulus volumes, so the grain count is conserved to solver
tolerance; the pressure gradient is taken on the faces where the velocities live, so a discrete
hydrostatic state is an exact steady solution (well balanced). Boundary conditions enter as ghost
values (no-slip: reflected velocity; axis: even φ, θ, v and u = 0) and as face fluxes given by the
wall plugins (heat flux from 2nd-order extrapolated wall values). Closures are evaluated on floored
φ, θ while the unknowns themselves stay unfloored.

The discrete energy budget is consistent by construction where it matters: the MAC gradient is the
negative adjoint of the divergence (pressure work), the corner shear heating is shared with the
annulus weights of the momentum stencil (viscous work = viscous heating), and the internal-energy
advection uses the mass fluxes (advection moves energy, it does not make it). What remains is the
O(h²) kinetic-energy transport of the advective form of the momentum equation.
"""

import numpy as np
from petsc4py import PETSc

from granpetsc.grid import PHI, THETA, U, V

PHI_MAX = 0.64  # random close packing: the Torquato branch of g0 diverges here
PHI_CEILING = PHI_MAX - 1e-6  # closures are evaluated below it so coefficients stay finite


class RZDiscretisation:
    """Residual of the r–z model; :meth:`ifunction` is the PETSc TS IFunction callback.

    ``closure`` and ``walls`` are plugin instances in SI units; ``frame_acceleration(t)`` gives
    z_b''(t)/g at scaled time t (0 for a static cell).
    """

    def __init__(self, grid, scales, closure, walls, frame_acceleration, phi_floor=1e-8,
                 theta_floor=1e-8):
        self.grid = grid
        self.scales = scales
        self.closure = closure
        self.walls = walls
        self.frame_acceleration = frame_acceleration
        self.phi_floor = float(phi_floor)
        self.theta_floor = float(theta_floor)
        zero = getattr(closure, "zero_terms", frozenset())
        self.has_dufour = "mu_phi" not in zero
        self.has_first_order_cooling = "zeta_U" not in zero
        self.reflect = {name: (-1.0 if wall.velocity_condition == "no_slip" else 1.0)
                        for name, wall in walls.items()}
        self.source = None
        self.function_evaluations = 0
        self._last_terms = None

    # ------------------------------------------------------------------ closure
    def coefficients(self, phi, theta):
        """Closure coefficients in scaled units on floored φ, θ (arrays of any shape)."""
        s = self.scales
        phic = np.clip(phi, self.phi_floor, PHI_CEILING)
        thc = np.maximum(theta, self.theta_floor)
        k = self.closure.coefficients(phic, thc * s.theta)
        out = {
            "p": k["p"] / s.pressure,
            "eta": k["eta"] / s.viscosity,
            "lambda_b": k["lambda_b"] / s.viscosity,
            "kappa": k["kappa"] / s.viscosity,
            "zeta0": k["zeta0"] / s.rate,
            "phi": phic,
            "theta": thc,
        }
        if self.has_dufour:
            out["mu_phi"] = k["mu_phi"] / (s.heat_flux * s.length)
        if self.has_first_order_cooling:
            out["zeta_U"] = np.asarray(k["zeta_U"], dtype=float)
        return out

    def pressure(self, phi, theta):
        """Scaled pressure p/(ρ_p g d) of scaled φ, θ."""
        return self.coefficients(phi, theta)["p"]

    def wall_heat_flux(self, name, phi_wall, theta_wall, p_wall, t):
        """Scaled energy flux into the gas through wall ``name`` from scaled wall values."""
        s = self.scales
        phic = np.clip(phi_wall, self.phi_floor, PHI_CEILING)
        thc = np.maximum(theta_wall, self.theta_floor)
        pc = np.maximum(p_wall, 0.0) * s.pressure
        flux = self.walls[name].heat_flux(phic, thc * s.theta, pc, t * s.time)
        return np.asarray(flux, dtype=float) / s.heat_flux

    # ----------------------------------------------------------- boundaries
    def fill_boundaries(self, P):
        """Ghost values beyond physical boundaries of padded patch ``P`` (..., ny+2, nx+2, 4), in place."""
        b = self.grid.bounds
        if b.axis:
            P[..., :, 0, PHI] = P[..., :, 1, PHI]
            P[..., :, 0, THETA] = P[..., :, 1, THETA]
            P[..., :, 0, U] = 0.0
            P[..., :, 0, V] = P[..., :, 1, V]
        if b.side:
            P[..., :, -2, U] = 0.0
            P[..., :, -1, U] = 0.0
            P[..., :, -1, PHI] = 2.0 * P[..., :, -2, PHI] - P[..., :, -3, PHI]
            P[..., :, -1, THETA] = 2.0 * P[..., :, -2, THETA] - P[..., :, -3, THETA]
            P[..., :, -1, V] = self.reflect["side"] * P[..., :, -2, V]
        if b.base:
            P[..., 0, :, V] = 0.0
            P[..., 0, :, PHI] = 2.0 * P[..., 1, :, PHI] - P[..., 2, :, PHI]
            P[..., 0, :, THETA] = 2.0 * P[..., 1, :, THETA] - P[..., 2, :, THETA]
            P[..., 0, :, U] = self.reflect["base"] * P[..., 1, :, U]
        if b.lid:
            P[..., -2, :, V] = 0.0
            P[..., -1, :, V] = 0.0
            P[..., -1, :, PHI] = 2.0 * P[..., -2, :, PHI] - P[..., -3, :, PHI]
            P[..., -1, :, THETA] = 2.0 * P[..., -2, :, THETA] - P[..., -3, :, THETA]
            P[..., -1, :, U] = self.reflect["lid"] * P[..., -2, :, U]

    def _wall_rows(self):
        """(wall, first interior row/column, second one, sign of q·e_normal) for owned walls.

        The heat-flux component along +z (base, lid) or +r (side) equals sign × (flux into gas).
        """
        b = self.grid.bounds
        inner = slice(1, -1)
        rows = []
        if b.base:
            rows.append(("base", (Ellipsis, 1, inner), (Ellipsis, 2, inner), 1.0))
        if b.lid:
            rows.append(("lid", (Ellipsis, -2, inner), (Ellipsis, -3, inner), -1.0))
        if b.side:
            rows.append(("side", (Ellipsis, inner, -2), (Ellipsis, inner, -3), -1.0))
        return rows

    # ---------------------------------------------------------------- terms
    def terms(self, t, X):
        """Every discrete term on the owned block of global state ``X`` at scaled time ``t``.

        Served from the last residual evaluation when that was at the same (t, X): the
        diagnostics after a step then cost no extra residual.
        """
        P = self.grid.padded_patch(X)
        cached = self._last_terms
        if cached is not None and cached[0] == t and np.array_equal(cached[1], P):
            return cached[2]
        self.fill_boundaries(P)
        return self.patch_terms(t, P)

    def patch_terms(self, t, P, coefficients=None):
        """Every discrete term from a boundary-filled padded patch ``P`` (..., ny+2, nx+2, 4).

        Returns a dict of owned arrays (..., ny, nx) — face quantities sit at the face stored
        with each cell — used by the residual, the Jacobian and the diagnostics. Leading axes
        of ``P`` are a batch (the Jacobian evaluates all colours at once). ``coefficients`` are
        the closure coefficients of ``P`` when the caller already has them.
        """
        g = self.grid
        phi, th, u, v = P[..., PHI], P[..., THETA], P[..., U], P[..., V]
        dr, dz = g.dr, g.dz
        rc = g.r_centre
        re = g.r_east
        k = self.coefficients(phi, th) if coefficients is None else coefficients
        p, eta, lam, kap = k["p"], k["eta"], k["lambda_b"], k["kappa"]
        e_ = Ellipsis
        c = (e_, slice(1, -1), slice(1, -1))
        E = (e_, slice(1, -1), slice(2, None))
        W = (e_, slice(1, -1), slice(None, -2))
        N = (e_, slice(2, None), slice(1, -1))
        S = (e_, slice(None, -2), slice(1, -1))
        SE = (e_, slice(None, -2), slice(2, None))
        NW = (e_, slice(2, None), slice(None, -2))
        SW = (e_, slice(None, -2), slice(None, -2))

        # cell-centred strain rates and stresses on padded cells 1..n+1
        shape = phi.shape
        dudr = np.zeros(shape)
        uor = np.zeros(shape)
        dvdz = np.zeros(shape)
        q = (e_, slice(1, None), slice(1, None))
        dudr[q] = (u[e_, 1:, 1:] - u[e_, 1:, :-1]) / dr
        uor[q] = 0.5 * (u[e_, 1:, 1:] + u[e_, 1:, :-1]) / rc[1:]
        dvdz[q] = (v[e_, 1:, 1:] - v[e_, :-1, 1:]) / dz
        div = dudr + uor + dvdz
        bulk = (lam - (2.0 / 3.0) * eta) * div
        trr = 2.0 * eta * dudr + bulk
        ttt = 2.0 * eta * uor + bulk
        tzz = 2.0 * eta * dvdz + bulk

        # corner shear rate, at (r_east[I], z_north[J]) for padded J, I in 0..n
        shear = np.zeros(shape)
        kk = (e_, slice(None, -1), slice(None, -1))
        shear[kk] = ((u[e_, 1:, :-1] - u[e_, :-1, :-1]) / dz
                     + (v[e_, :-1, 1:] - v[e_, :-1, :-1]) / dr)
        if g.bounds.axis:
            shear[e_, :, 0] = 0.0
        eta_k = np.zeros(shape)
        eta_k[kk] = 0.25 * (eta[e_, :-1, :-1] + eta[e_, 1:, :-1] + eta[e_, :-1, 1:]
                            + eta[e_, 1:, 1:])
        trz = eta_k * shear

        out = {"phi": phi[c], "theta": th[c], "u": u[c], "v": v[c], "p": p[c], "div": div[c]}

        # ---- mass (conservative, central face values)
        rflux = re[:-1] * 0.5 * (phi[e_, :, :-1] + phi[e_, :, 1:]) * u[e_, :, :-1]
        zflux = 0.5 * (phi[e_, :-1, :] + phi[e_, 1:, :]) * v[e_, :-1, :]
        out["mass"] = ((rflux[e_, 1:-1, 1:] - rflux[e_, 1:-1, :-1]) / (rc[1:-1] * dr)
                       + (zflux[e_, 1:, 1:-1] - zflux[e_, :-1, 1:-1]) / dz)

        # ---- radial momentum on east faces
        phi_e = 0.5 * (phi[c] + phi[E])
        out["phi_east"] = phi_e
        rtrr = rc * trr
        re_c = re[1:-1]
        out["u_inertia_coeff"] = np.maximum(phi_e, self.phi_floor)
        vbar_e = 0.25 * (v[c] + v[E] + v[S] + v[SE])
        out["u_advection"] = (u[c] * (u[E] - u[W]) / (2.0 * dr)
                              + vbar_e * (u[N] - u[S]) / (2.0 * dz))
        out["u_momentum"] = ((p[E] - p[c]) / dr
                             - (rtrr[E] - rtrr[c]) / (re_c * dr)
                             - (trz[c] - trz[S]) / dz
                             + 0.5 * (ttt[c] + ttt[E]) / re_c)

        # ---- axial momentum on north faces
        phi_n = 0.5 * (phi[c] + phi[N])
        out["phi_north"] = phi_n
        rtrz = re * trz
        out["v_inertia_coeff"] = np.maximum(phi_n, self.phi_floor)
        ubar_n = 0.25 * (u[c] + u[N] + u[W] + u[NW])
        out["v_advection"] = (ubar_n * (v[E] - v[W]) / (2.0 * dr)
                              + v[c] * (v[N] - v[S]) / (2.0 * dz))
        out["body_force"] = phi_n * (1.0 + self.frame_acceleration(t))
        out["v_momentum"] = ((p[N] - p[c]) / dz
                             - (rtrz[c] - rtrz[W]) / (rc[1:-1] * dr)
                             - (tzz[N] - tzz[c]) / dz)

        # ---- energy
        kap_r = 0.5 * (kap[e_, 1:-1, :-1] + kap[e_, 1:-1, 1:])
        qr = -kap_r * (th[e_, 1:-1, 1:] - th[e_, 1:-1, :-1]) / dr    # (..., ny, nx+1): faces 0..nx
        kap_z = 0.5 * (kap[e_, :-1, 1:-1] + kap[e_, 1:, 1:-1])
        qz = -kap_z * (th[e_, 1:, 1:-1] - th[e_, :-1, 1:-1]) / dz    # (..., ny+1, nx): faces 0..ny
        if self.has_dufour:
            # −μ_φ∇φ written as −(φμ_φ)∇ln φ (closures.md §2): φμ_φ = θκ0μ* stays finite as φ → 0
            dufour = k["phi"] * k["mu_phi"]
            log_phi = np.log(k["phi"])
            qr -= (0.5 * (dufour[e_, 1:-1, :-1] + dufour[e_, 1:-1, 1:])
                   * (log_phi[e_, 1:-1, 1:] - log_phi[e_, 1:-1, :-1]) / dr)
            qz -= (0.5 * (dufour[e_, :-1, 1:-1] + dufour[e_, 1:, 1:-1])
                   * (log_phi[e_, 1:, 1:-1] - log_phi[e_, :-1, 1:-1]) / dz)
        wall_flux = {}
        for name, inner, second, sign in self._wall_rows():
            values = [1.5 * f[inner] - 0.5 * f[second] for f in (phi, th, p)]
            flux = self.wall_heat_flux(name, *values, t)
            if name == "base":
                qz[e_, 0, :] = sign * flux
            elif name == "lid":
                qz[e_, -1, :] = sign * flux
            else:
                qr[e_, :, -1] = sign * flux
            wall_flux[name] = flux
            out[name + "_phi"], out[name + "_theta"] = values[0], values[1]
        out["wall_flux"] = wall_flux
        rq = re[:-1] * qr
        out["heat_conduction"] = ((rq[e_, :, 1:] - rq[e_, :, :-1]) / (rc[1:-1] * dr)
                                  + (qz[e_, 1:, :] - qz[e_, :-1, :]) / dz)
        # (3/2)φ u·∇θ in flux form: with the mass fluxes above, Σ (3/2)θ ∂φ/∂t + this term
        # telescopes, so advection neither creates nor destroys internal energy
        out["energy_advection"] = 0.75 * (
            (rflux[e_, 1:-1, 1:] * (th[E] - th[c]) + rflux[e_, 1:-1, :-1] * (th[c] - th[W]))
            / (rc[1:-1] * dr)
            + (zflux[e_, 1:, 1:-1] * (th[N] - th[c]) + zflux[e_, :-1, 1:-1] * (th[c] - th[S])) / dz)
        # corner shear dissipation η_k γ_k² shared by the four cells around a corner with the
        # corner's annulus weight, so Σ Φ_v dV equals the discrete viscous work exactly
        sd = eta_k * shear ** 2 * re
        corner_heating = 0.25 * (sd[c] + sd[S] + sd[W] + sd[SW]) / rc[1:-1]
        dc = div[c]
        out["viscous_heating"] = (2.0 * eta[c] * (dudr[c] ** 2 + uor[c] ** 2 + dvdz[c] ** 2
                                                  - dc ** 2 / 3.0)
                                  + corner_heating + lam[c] * dc ** 2)
        rate = k["zeta0"][c]
        if self.has_first_order_cooling:
            rate = rate + k["zeta_U"][c] * dc
        out["dissipation"] = 1.5 * k["phi"][c] * k["theta"][c] * rate
        out["pressure_work"] = p[c] * dc
        out["energy_inertia_coeff"] = 1.5 * np.maximum(phi[c], self.phi_floor)
        return out

    # ------------------------------------------------------------- residual
    def patch_residual(self, t, P, xdot, raw, coefficients=None):
        """Residual (..., ny, nx, 4) and the terms, from a boundary-filled padded patch ``P``.

        ``xdot`` are the owned time derivatives and ``raw`` the owned unknowns before the
        boundary fill (the wall-face velocities are algebraic unknowns held at zero).
        """
        T = self.patch_terms(t, P, coefficients)
        F = np.empty(raw.shape)
        F[..., PHI] = xdot[..., PHI] + T["mass"]
        F[..., U] = T["u_inertia_coeff"] * (xdot[..., U] + T["u_advection"]) + T["u_momentum"]
        F[..., V] = (T["v_inertia_coeff"] * (xdot[..., V] + T["v_advection"])
                     + T["v_momentum"] + T["body_force"])
        F[..., THETA] = (T["energy_inertia_coeff"] * xdot[..., THETA] + T["energy_advection"]
                         + T["heat_conduction"] + T["pressure_work"] - T["viscous_heating"]
                         + T["dissipation"])
        if self.grid.bounds.side:
            F[..., :, -1, U] = raw[..., :, -1, U]
        if self.grid.bounds.lid:
            F[..., -1, :, V] = raw[..., -1, :, V]
        if self.source is not None:
            F -= self.source(t)
        return F, T

    def residual_arrays(self, t, X, Xdot_owned):
        """Owned residual (ny, nx, 4) of the implicit form F(t, X, Ẋ) = 0."""
        P = self.grid.padded_patch(X)
        unfilled = P.copy()
        raw = P[1:-1, 1:-1].copy()
        self.fill_boundaries(P)
        F, T = self.patch_residual(t, P, Xdot_owned, raw)
        self._last_terms = (t, unfilled, T)
        if np.any(raw[..., PHI] >= PHI_MAX) or not np.all(np.isfinite(F)):
            F[...] = np.nan  # outside the closure's domain: make SNES/TS reject and retry the step
        return F

    def ifunction(self, ts, t, X, Xdot, F):
        """PETSc TS IFunction: F ← F(t, X, Ẋ)."""
        self.function_evaluations += 1
        Fa = self.residual_arrays(t, X, self.grid.owned(Xdot))
        with F as f:
            f.reshape(Fa.shape)[...] = Fa

    # ------------------------------------------------------------- Jacobian
    def _jacobian_layout(self):
        """Colouring and block-column layout of the owned rows (computed once)."""
        if getattr(self, "_layout", None) is not None:
            return self._layout
        g = self.grid
        NY, NX = g.ny + 2, g.nx + 2
        gny, gnx = g.gye - g.gys, g.gxe - g.gxs
        jg = np.arange(g.ys - 1, g.ye + 1)[:, None] * np.ones((1, NX), dtype=int)
        ig = np.ones((NY, 1), dtype=int) * np.arange(g.xs - 1, g.xe + 1)[None, :]
        jl, il = jg - g.gys, ig - g.gxs
        unknown = (jl >= 0) & (jl < gny) & (il >= 0) & (il < gnx)
        cell_colour = (ig % 3) + 3 * (jg % 3)
        J0, I0 = np.meshgrid(np.arange(1, NY - 1), np.arange(1, NX - 1), indexing="ij")
        cols = np.empty((g.ny, g.nx, 9), dtype=PETSc.IntType)
        for nb, (dj, di) in enumerate((dj, di) for dj in (-1, 0, 1) for di in (-1, 0, 1)):
            jj, ii = J0 + dj, I0 + di
            cols[..., nb] = np.where(unknown[jj, ii], jl[jj, ii] * gnx + il[jj, ii], -1)
        comp = np.arange(4, dtype=PETSc.IntType)
        point_cols = np.where(cols[..., None] >= 0, cols[..., None] * 4 + comp, -1)
        point_cols = np.broadcast_to(point_cols[:, :, None], (g.ny, g.nx, 4, 9, 4))
        colours = []
        for cc in range(9):
            di = (cc % 3 - ig[1:-1, 1:-1] + 1) % 3 - 1
            dj = (cc // 3 - jg[1:-1, 1:-1] + 1) % 3 - 1
            colours.append((cell_colour == cc, (dj + 1) * 3 + (di + 1), J0 + dj, I0 + di))
        self._layout = {"unknown": unknown, "colours": colours,
                        "rows_j": J0 - 1, "rows_i": I0 - 1,
                        "cols": np.ascontiguousarray(point_cols, dtype=PETSc.IntType).reshape(-1, 36),
                        "rows": np.ascontiguousarray(
                            ((J0 - g.gys + g.ys - 1) * gnx + (I0 - g.gxs + g.xs - 1))[..., None] * 4
                            + comp, dtype=PETSc.IntType).reshape(-1, 1)}
        return self._layout

    def jacobian_blocks(self, t, P0, xdot, shift, batch_cells=60000):
        """dF/dX + shift·dF/dẊ as (ny, nx, 4, 9, 4) blocks [row cell, row comp, neighbour, col comp].

        Forward differences of the residual for the 36 colours of the 3×3 × dof stencil (the same
        colouring PETSc's -snes_fd_color uses), evaluated as numpy batches; ∂F/∂Ẋ is diagonal
        and exact. Velocity perturbations leave the closure unchanged, so their batches reuse
        the unperturbed coefficients.
        """
        g = self.grid
        L = self._jacobian_layout()
        raw0 = P0[1:-1, 1:-1].copy()
        P = P0.copy()
        self.fill_boundaries(P)
        k0 = self.coefficients(P[..., PHI], P[..., THETA])
        F0, T0 = self.patch_residual(t, P, xdot, raw0, k0)
        h = 1.5e-8 * np.maximum(np.abs(P0), 1e-2) * L["unknown"][..., None]
        blocks = np.zeros((g.ny, g.nx, 4, 9, 4))
        per_batch = max(1, batch_cells // P0[..., 0].size)
        rj, ri = L["rows_j"], L["rows_i"]
        chunks = []
        for comps, coefficients in (((PHI, THETA), None), ((U, V), k0)):
            seeds = [(cc, comp) for cc in range(9) for comp in comps]
            chunks += [(seeds[i:i + per_batch], coefficients)
                       for i in range(0, len(seeds), per_batch)]
        for chunk, coefficients in chunks:
            Pb = np.repeat(P0[None], len(chunk), axis=0)
            for b, (cc, comp) in enumerate(chunk):
                mask = L["colours"][cc][0]
                Pb[b, ..., comp] += np.where(mask, h[..., comp], 0.0)
            rawb = Pb[:, 1:-1, 1:-1].copy()
            self.fill_boundaries(Pb)
            Fb, _ = self.patch_residual(t, Pb, xdot, rawb, coefficients)
            Fb -= F0
            for b, (cc, comp) in enumerate(chunk):
                _, nb, cj, ci = L["colours"][cc]
                hc = h[cj, ci, comp]
                inv = np.divide(1.0, hc, out=np.zeros_like(hc), where=hc > 0)
                blocks[rj, ri, :, nb, comp] = Fb[b] * inv[..., None]
        diag = np.stack([np.ones((g.ny, g.nx)), T0["energy_inertia_coeff"],
                         T0["u_inertia_coeff"], T0["v_inertia_coeff"]], axis=-1)
        if g.bounds.side:
            diag[:, -1, U] = 0.0
        if g.bounds.lid:
            diag[-1, :, V] = 0.0
        for comp in range(4):
            blocks[..., comp, 4, comp] += shift * diag[..., comp]
        return blocks

    def ijacobian(self, ts, t, X, Xdot, shift, J, Pmat):
        """PETSc TS IJacobian: J ← dF/dX + shift·dF/dẊ (batched coloured differences)."""
        g = self.grid
        P0 = g.padded_patch(X).copy()
        blocks = self.jacobian_blocks(t, P0, g.owned(Xdot), shift)
        L = self._jacobian_layout()
        Pmat.setValuesLocalRCV(L["rows"], L["cols"], blocks.reshape(-1, 36),
                               addv=PETSc.InsertMode.INSERT_VALUES)
        Pmat.assemble()
        if J != Pmat:
            J.assemble()
