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
"""

import numpy as np

from granpetsc.grid import PHI, THETA, U, V

WALL_NAMES = ("base", "side", "lid")
PHI_MAX = 0.64  # random close packing: the Torquato branch of g0 diverges here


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
        self.reflect = {name: (-1.0 if walls[name].velocity_condition == "no_slip" else 1.0)
                        for name in WALL_NAMES}
        self.source = None
        self.function_evaluations = 0

    # ------------------------------------------------------------------ closure
    def coefficients(self, phi, theta):
        """Closure coefficients in scaled units on floored φ, θ (arrays of any shape)."""
        s = self.scales
        phic = np.maximum(phi, self.phi_floor)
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
        phic = np.maximum(phi_wall, self.phi_floor)
        thc = np.maximum(theta_wall, self.theta_floor)
        pc = np.maximum(p_wall, 0.0) * s.pressure
        flux = self.walls[name].heat_flux(phic, thc * s.theta, pc, t * s.time)
        return np.asarray(flux, dtype=float) / s.heat_flux

    # ----------------------------------------------------------- boundaries
    def fill_boundaries(self, P):
        """Ghost values beyond physical boundaries of padded patch ``P`` (ny+2, nx+2, 4), in place."""
        b = self.grid.bounds
        if b.axis:
            P[:, 0, PHI] = P[:, 1, PHI]
            P[:, 0, THETA] = P[:, 1, THETA]
            P[:, 0, U] = 0.0
            P[:, 0, V] = P[:, 1, V]
        if b.side:
            P[:, -2, U] = 0.0
            P[:, -1, U] = 0.0
            P[:, -1, PHI] = 2.0 * P[:, -2, PHI] - P[:, -3, PHI]
            P[:, -1, THETA] = 2.0 * P[:, -2, THETA] - P[:, -3, THETA]
            P[:, -1, V] = self.reflect["side"] * P[:, -2, V]
        if b.base:
            P[0, :, V] = 0.0
            P[0, :, PHI] = 2.0 * P[1, :, PHI] - P[2, :, PHI]
            P[0, :, THETA] = 2.0 * P[1, :, THETA] - P[2, :, THETA]
            P[0, :, U] = self.reflect["base"] * P[1, :, U]
        if b.lid:
            P[-2, :, V] = 0.0
            P[-1, :, V] = 0.0
            P[-1, :, PHI] = 2.0 * P[-2, :, PHI] - P[-3, :, PHI]
            P[-1, :, THETA] = 2.0 * P[-2, :, THETA] - P[-3, :, THETA]
            P[-1, :, U] = self.reflect["lid"] * P[-2, :, U]

    def _wall_rows(self):
        """(wall, first interior row/column, second one, sign of q·e_normal) for owned walls.

        The heat-flux component along +z (base, lid) or +r (side) equals sign × (flux into gas).
        """
        b = self.grid.bounds
        inner = slice(1, -1)
        rows = []
        if b.base:
            rows.append(("base", (1, inner), (2, inner), 1.0))
        if b.lid:
            rows.append(("lid", (-2, inner), (-3, inner), -1.0))
        if b.side:
            rows.append(("side", (inner, -2), (inner, -3), -1.0))
        return rows

    # ---------------------------------------------------------------- terms
    def terms(self, t, X):
        """Every discrete term on the owned block of state ``X`` at scaled time ``t``.

        Returns a dict of owned arrays (ny, nx) — face quantities sit at the face stored with
        each cell — used by the residual and by the diagnostics.
        """
        g = self.grid
        P = g.padded_patch(X)
        self.fill_boundaries(P)
        phi, th, u, v = P[..., PHI], P[..., THETA], P[..., U], P[..., V]
        dr, dz = g.dr, g.dz
        rc = g.r_centre[None, :]
        re = g.r_east[None, :]
        k = self.coefficients(phi, th)
        p, eta, lam, kap = k["p"], k["eta"], k["lambda_b"], k["kappa"]
        c = (slice(1, -1), slice(1, -1))
        E = (slice(1, -1), slice(2, None))
        W = (slice(1, -1), slice(None, -2))
        N = (slice(2, None), slice(1, -1))
        S = (slice(None, -2), slice(1, -1))

        # cell-centred strain rates and stresses on padded cells 1..n+1
        shape = phi.shape
        dudr = np.zeros(shape)
        uor = np.zeros(shape)
        dvdz = np.zeros(shape)
        q = (slice(1, None), slice(1, None))
        dudr[q] = (u[1:, 1:] - u[1:, :-1]) / dr
        uor[q] = 0.5 * (u[1:, 1:] + u[1:, :-1]) / rc[:, 1:]
        dvdz[q] = (v[1:, 1:] - v[:-1, 1:]) / dz
        div = dudr + uor + dvdz
        bulk = (lam - (2.0 / 3.0) * eta) * div
        trr = 2.0 * eta * dudr + bulk
        ttt = 2.0 * eta * uor + bulk
        tzz = 2.0 * eta * dvdz + bulk

        # corner shear rate, at (r_east[I], z_north[J]) for padded J, I in 0..n
        shear = np.zeros(shape)
        k_ = (slice(None, -1), slice(None, -1))
        shear[k_] = (u[1:, :-1] - u[:-1, :-1]) / dz + (v[:-1, 1:] - v[:-1, :-1]) / dr
        if g.bounds.axis:
            shear[:, 0] = 0.0
        eta_k = np.zeros(shape)
        eta_k[k_] = 0.25 * (eta[:-1, :-1] + eta[1:, :-1] + eta[:-1, 1:] + eta[1:, 1:])
        trz = eta_k * shear

        out = {"phi": phi[c], "theta": th[c], "u": u[c], "v": v[c], "p": p[c], "div": div[c],
               "u_centre": 0.5 * (u[c] + u[W]), "v_centre": 0.5 * (v[c] + v[S])}

        # ---- mass (conservative, central face values)
        rflux = re[:, :-1] * 0.5 * (phi[:, :-1] + phi[:, 1:]) * u[:, :-1]   # east face of padded cell I
        zflux = 0.5 * (phi[:-1, :] + phi[1:, :]) * v[:-1, :]        # north face of padded cell J
        out["mass"] = ((rflux[1:-1, 1:] - rflux[1:-1, :-1]) / (rc[:, 1:-1] * dr)
                       + (zflux[1:, 1:-1] - zflux[:-1, 1:-1]) / dz)

        # ---- radial momentum on east faces
        phi_e = 0.5 * (phi[c] + phi[E])
        rtrr = rc * trr
        re_c = re[:, 1:-1]
        out["u_inertia_coeff"] = np.maximum(phi_e, self.phi_floor)
        vbar_e = 0.25 * (v[c] + v[E] + v[S] + v[:-2, 2:])
        out["u_advection"] = (u[c] * (u[E] - u[W]) / (2.0 * dr)
                              + vbar_e * (u[N] - u[S]) / (2.0 * dz))
        out["u_momentum"] = ((p[E] - p[c]) / dr
                             - (rtrr[E] - rtrr[c]) / (re_c * dr)
                             - (trz[c] - trz[S]) / dz
                             + 0.5 * (ttt[c] + ttt[E]) / re_c)

        # ---- axial momentum on north faces
        phi_n = 0.5 * (phi[c] + phi[N])
        rtrz = re * trz
        out["v_inertia_coeff"] = np.maximum(phi_n, self.phi_floor)
        ubar_n = 0.25 * (u[c] + u[N] + u[W] + u[2:, :-2])
        out["v_advection"] = (ubar_n * (v[E] - v[W]) / (2.0 * dr)
                              + v[c] * (v[N] - v[S]) / (2.0 * dz))
        out["body_force"] = phi_n * (1.0 + self.frame_acceleration(t))
        out["v_momentum"] = ((p[N] - p[c]) / dz
                             - (rtrz[c] - rtrz[W]) / (rc[:, 1:-1] * dr)
                             - (tzz[N] - tzz[c]) / dz)

        # ---- energy
        kap_r = 0.5 * (kap[1:-1, :-1] + kap[1:-1, 1:])
        qr = -kap_r * (th[1:-1, 1:] - th[1:-1, :-1]) / dr           # (ny, nx+1): faces 0..nx
        kap_z = 0.5 * (kap[:-1, 1:-1] + kap[1:, 1:-1])
        qz = -kap_z * (th[1:, 1:-1] - th[:-1, 1:-1]) / dz           # (ny+1, nx): faces 0..ny
        if self.has_dufour:
            mu = k["mu_phi"]
            qr -= 0.5 * (mu[1:-1, :-1] + mu[1:-1, 1:]) * (phi[1:-1, 1:] - phi[1:-1, :-1]) / dr
            qz -= 0.5 * (mu[:-1, 1:-1] + mu[1:, 1:-1]) * (phi[1:, 1:-1] - phi[:-1, 1:-1]) / dz
        wall_flux = {}
        for name, inner, second, sign in self._wall_rows():
            values = [1.5 * f[inner] - 0.5 * f[second] for f in (phi, th, p)]
            flux = self.wall_heat_flux(name, *values, t)
            if name in ("base", "lid"):
                qz[0 if name == "base" else -1, :] = sign * flux
            else:
                qr[:, -1] = sign * flux
            wall_flux[name] = flux
            out[name + "_phi"], out[name + "_theta"] = values[0], values[1]
        out["wall_flux"] = wall_flux
        rq = re[:, :-1] * qr
        out["heat_conduction"] = ((rq[:, 1:] - rq[:, :-1]) / (rc[:, 1:-1] * dr)
                                  + (qz[1:] - qz[:-1]) / dz)
        out["theta_advection"] = (0.5 * (u[c] * (th[E] - th[c]) + u[W] * (th[c] - th[W])) / dr
                                  + 0.5 * (v[c] * (th[N] - th[c]) + v[S] * (th[c] - th[S])) / dz)
        sh2 = shear ** 2
        corner_sh2 = 0.25 * (sh2[c] + sh2[S] + sh2[W] + sh2[:-2, :-2])
        dc = div[c]
        out["viscous_heating"] = (2.0 * eta[c] * (dudr[c] ** 2 + uor[c] ** 2 + dvdz[c] ** 2
                                                  - dc ** 2 / 3.0)
                                  + eta[c] * corner_sh2 + lam[c] * dc ** 2)
        rate = k["zeta0"][c]
        if self.has_first_order_cooling:
            rate = rate + k["zeta_U"][c] * dc
        out["dissipation"] = 1.5 * k["phi"][c] * k["theta"][c] * rate
        out["pressure_work"] = p[c] * dc
        out["energy_inertia_coeff"] = 1.5 * np.maximum(phi[c], self.phi_floor)
        return out

    # ------------------------------------------------------------- residual
    def residual_arrays(self, t, X, Xdot_owned):
        """Owned residual (ny, nx, 4) of the implicit form F(t, X, Ẋ) = 0."""
        T = self.terms(t, X)
        g = self.grid
        F = np.empty((g.ny, g.nx, 4))
        F[..., PHI] = Xdot_owned[..., PHI] + T["mass"]
        F[..., U] = (T["u_inertia_coeff"] * (Xdot_owned[..., U] + T["u_advection"])
                     + T["u_momentum"])
        F[..., V] = (T["v_inertia_coeff"] * (Xdot_owned[..., V] + T["v_advection"])
                     + T["v_momentum"] + T["body_force"])
        F[..., THETA] = (T["energy_inertia_coeff"] * (Xdot_owned[..., THETA] + T["theta_advection"])
                         + T["heat_conduction"] + T["pressure_work"] - T["viscous_heating"]
                         + T["dissipation"])
        raw = g.owned(X)
        if g.bounds.side:
            F[:, -1, U] = raw[:, -1, U]
        if g.bounds.lid:
            F[-1, :, V] = raw[-1, :, V]
        if self.source is not None:
            F -= self.source(t)
        if np.any(raw[..., PHI] >= PHI_MAX):
            F[...] = np.nan  # outside the closure's domain: make SNES/TS reject and retry the step
        return F

    def ifunction(self, ts, t, X, Xdot, F):
        """PETSc TS IFunction: F ← F(t, X, Ẋ)."""
        self.function_evaluations += 1
        Fa = self.residual_arrays(t, X, self.grid.owned(Xdot))
        with F as f:
            f.reshape(Fa.shape)[...] = Fa
