"""The chapter-7 column as a boundary-value problem in the mass coordinate (thesis §7.5).

Equations (scaled variables z* = z√(1−e²)/d, T* = T√(1−e²)/(gd), Eq. 7.10–7.11; η the packing
fraction; stars dropped below):

- momentum, Eq. 7.12:   d(p_c T)/dz + η = 0.  With the reduced pressure ηZ(η) = η(1 + 4ηχ) and
  the gravity factor α this is d(ηZ T)/dz = −α η, where α = 1 (``gravity: physical``: the π/6
  that the printed Eq. 7.12 loses against Eq. 7.14 restored, DESIGN §8) or α = π/6
  (``gravity: literal``: p_c = ηZ/(π/6) of Eq. 7.6 with d = 1 read as printed);
- energy, Eq. 7.13:     d/dz(κ_c √T dT/dz) − γ_c T^{3/2} = 0;
- mass, Eq. 7.14:       ∫_0^∞ η dz = M ≡ N* π/6;
- base, Eq. 7.15:       dT/dz|_0 = −C_φ η0 Fr/κ_c(η0), C_φ = 1 + a η0 χ(η0) (Eq. 7.16 fit); the
  printed equation gives the magnitude, heat flows up, T falls with height;
- top: zero heat flux as z → ∞.

Mass coordinate m(z) = ∫_z^∞ η dz' ∈ [0, M] (m = 0 is z = ∞, m = M the base; dm/dz = −η).
The momentum equation integrates exactly: ηZ(η) T = α m, so η(m, T) is a scalar inversion of the
equation of state, and with y = ln T the energy equation becomes

    d/dm( Q y' ) = S,   Q = κ_c η T^{3/2},   S = (γ_c/η) T^{3/2},

a second-order ODE on [0, M].  m = 0 is a regular singular point (Q, S ∝ m): its regular solution has
y'(0) = 0 (the other one, ∝ ln m, carries a finite flux to infinity and is excluded by the top
condition).  The base condition becomes κ_c(η0) T0 y'(M) = C_φ(η0) Fr.  Height follows from
z(m) = ∫_m^M dm'/η(m') (logarithmic at m → 0: the column is semi-infinite; no lid).

Dilute limit (χ = 1, Z = 1, κ_c = κ_c0): (1/m)(m u')' = λ² u for u = √T, so √T = A I0(λm) with
λ² = 36/(π^{3/2} κ_c0) for either gravity (α cancels), see :func:`dilute_closed_form`.

The variants map onto each other exactly: with T_lit = α T_phys the literal problem at Fr is the
physical one at Fr/α (η(z) unchanged), so ``literal`` is the physical column with gravity × π/6.

Richman's elastic flat base (thesis Eq. 3.34) in these variables gives exactly the form of Eq. 7.15,
the √T* of the scaled flux q* = κ_c √T* dT*/dz* cancelling against Richman's p/√θ, with
C_φ = (12√2/π^{3/2}) Z(η0) √(θ0/(θ0 + ⟨V²⟩)) → 3.05 as η0 → 0: the thesis's C_φ → 1 is a fit
(§7.8), not this limit; the model uses the thesis's form as printed.

Discretisation: Chebyshev–Gauss–Lobatto collocation in m (spectral: T is smooth in m) under the
map m = M sinh(βξ)/sinh β, which gives a cold dense top its thin dilute layer (width ~ T∞/α in m)
when β > 0 (chosen by :func:`solve` from the spectral tail); Newton with an analytic Jacobian and a
backtracking line search from the dilute closed form or a sweep neighbour, continuation in Fr and
N* when that fails.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.special import ive

from .chebyshev import Chebyshev
from .closures import GAMMA_COEFF, KAPPA_C0, ColumnClosure, node_state

#: Rows of closures.node_state.
STATE_ROWS = ("T", "eta", "eta_y", "kap", "dkap", "chi", "dchi", "Q", "Q_y", "S", "S_y")

#: Gravity factors α of the momentum equation (see module docstring).
GRAVITY = {"physical": 1.0, "literal": math.pi / 6.0}
#: λ² of the dilute closed form, 36/(π^{3/2} κ_c0).
LAMBDA2 = 0.5 * GAMMA_COEFF / KAPPA_C0


class ColumnSolveError(RuntimeError):
    """Newton did not converge."""


@dataclass(frozen=True)
class ColumnProblem:
    """One column: loading ``N_star``, Froude number ``Fr``, C_φ coefficient ``a``, ``gravity``
    ('physical' or 'literal') and the closure."""

    N_star: float
    Fr: float
    a: float
    gravity: str = "physical"
    closure: ColumnClosure = field(default_factory=ColumnClosure)

    @property
    def mass(self) -> float:
        """M = N* π/6 (Eq. 7.14)."""
        return self.N_star * math.pi / 6.0

    @property
    def alpha(self) -> float:
        return GRAVITY[self.gravity]

    def c_phi(self, eta):
        """C_φ = 1 + a η χ(η) (Eq. 7.16's fitted form) and dC_φ/dη."""
        chi, dchi = self.closure.chi(eta)
        return 1.0 + self.a * eta * chi, self.a * (chi + eta * dchi)


def dilute_closed_form(problem: ColumnProblem):
    """Dilute limit (χ = 1 in every closure and in C_φ, Z = 1): (T0, λ) with
    T(m) = T0 [I0(λm)/I0(λM)]², i.e. √T = A I0(λm), λ² = 36/(π^{3/2} κ_c0).

    The base condition κ_c0 dT/dm|_M = (1 + a α M/T0) Fr, with dT/dm|_M = b T0 and
    b = 2λ I1(λM)/I0(λM), is the quadratic κ_c0 b T0² − Fr T0 − Fr a α M = 0.
    """
    lam = math.sqrt(LAMBDA2)
    M, Fr = problem.mass, problem.Fr
    b = 2.0 * lam * ive(1, lam * M) / ive(0, lam * M)
    t0 = (Fr + math.sqrt(Fr * Fr + 4.0 * KAPPA_C0 * b * Fr * problem.a * problem.alpha * M)) / (
        2.0 * KAPPA_C0 * b)
    return t0, lam


def dilute_temperature(problem: ColumnProblem, m):
    """T(m) of the dilute closed form (see :func:`dilute_closed_form`)."""
    t0, lam = dilute_closed_form(problem)
    M = problem.mass
    m = np.asarray(m, dtype=float)
    # I0 scaled by e^{-x} (ive) so that large λM stays finite
    return t0 * (ive(0, lam * m) / ive(0, lam * M) * np.exp(lam * (m - M))) ** 2


# ----------------------------------------------------------------------------- Newton


class _Discrete:
    """Residual and Jacobian of the collocated problem in y = ln T at the nodes of ``grid``."""

    def __init__(self, problem: ColumnProblem, grid: Chebyshev):
        self.p = problem
        self.g = grid
        self.m = grid.s

    def state(self, y):
        """Node values (see :func:`closures.node_state`) and C_φ, dC_φ/dη at the base."""
        p, cl = self.p, self.p.closure
        r = node_state(self.m, y, p.alpha, cl.collisional, cl.dilute)
        st = {k: r[i] for i, k in enumerate(STATE_ROWS)}
        eta0, chi0, dchi0 = st["eta"][-1], st["chi"][-1], st["dchi"][-1]
        st["cphi"] = 1.0 + p.a * eta0 * chi0
        st["dcphi"] = p.a * (chi0 + eta0 * dchi0)
        return st

    def residual(self, y, jacobian=False):
        """Scaled residual F (and its Jacobian): row 0 y'(0) = 0 (regularity / zero flux at the
        top), rows 1..N−1 the energy equation divided by η T^{3/2}, row N the base condition
        κ_c T0 y'(M)/(C_φ Fr) − 1."""
        st = self.state(y)
        D, Fr = self.g.D, self.p.Fr
        dy = D @ y
        flux = st["Q"] * dy
        F = D @ flux - st["S"]
        eta, T = st["eta"], st["T"]
        scale = np.ones_like(y)
        with np.errstate(divide="ignore"):
            scale[1:-1] = 1.0 / (eta[1:-1] * T[1:-1] ** 1.5)
        F = F * scale
        F[0] = dy[0]
        k0, T0, cphi = st["kap"][-1], T[-1], st["cphi"]
        F[-1] = k0 * T0 * dy[-1] / (cphi * Fr) - 1.0
        if not jacobian:
            return F, st
        J = D @ (st["Q"][:, None] * D) + D * (dy * st["Q_y"])[None, :]
        J[np.diag_indices_from(J)] -= st["S_y"]
        J *= scale[:, None]
        J[0] = D[0]
        eta_y0 = st["eta_y"][-1]
        row = k0 * T0 * D[-1] / (cphi * Fr)
        d_last = (st["dkap"][-1] * eta_y0 * T0 + k0 * T0) * dy[-1] / (cphi * Fr) \
            - k0 * T0 * dy[-1] * st["dcphi"] * eta_y0 / (cphi**2 * Fr)
        row[-1] += d_last
        J[-1] = row
        return F, st, J


def newton(disc: _Discrete, y, tol=1e-11, maxit=100):
    """Damped Newton on :meth:`_Discrete.residual`; returns (y, state, iterations, |F|)."""
    F, st, J = disc.residual(y, jacobian=True)
    fnorm = np.linalg.norm(F, np.inf)
    for it in range(1, maxit + 1):
        try:
            dy = np.linalg.solve(J, -F)
        except np.linalg.LinAlgError as exc:
            raise ColumnSolveError(f"singular Jacobian at Newton iteration {it}") from exc
        # keep a step in ln T below 2 (a factor e² in T) and backtrack on |F|
        lam = min(1.0, 2.0 / max(np.max(np.abs(dy)), 1e-300))
        while True:
            y_new = y + lam * dy
            F_new, st_new = disc.residual(y_new)
            f_new = np.linalg.norm(F_new, np.inf)
            if np.isfinite(f_new) and (f_new < (1.0 - 1e-4 * lam) * fnorm or lam < 1e-3):
                break
            lam *= 0.5
        step = lam * np.max(np.abs(dy))
        y, fnorm = y_new, f_new
        if not np.isfinite(fnorm):
            raise ColumnSolveError(f"non-finite residual at Newton iteration {it}")
        if step < tol:
            F, st = F_new, st_new
            return y, st, it, fnorm
        F, st, J = disc.residual(y, jacobian=True)
    raise ColumnSolveError(f"Newton did not converge in {maxit} iterations (|F| = {fnorm:.3g})")


# ----------------------------------------------------------------------------- solution


class ColumnSolution:
    """The converged column: node values in the mass coordinate and what follows from them.

    Heights come from z(m) = ∫_m^M dm'/η = (T∞/α) ln(M/m) + ∫_m^M h dm', h = (TZ/α − T∞/α)/m
    smooth (m/η = TZ(η)/α), so z is spectrally accurate and logarithmic as m → 0 (z → ∞).
    """

    def __init__(self, problem, grid, y, state, iterations):
        self.problem, self.grid, self.y, self.iterations = problem, grid, y, iterations
        self.state = state
        self.m = grid.s
        self.T = state["T"]
        self.eta = state["eta"]
        cl, alpha = problem.closure, problem.alpha
        pz, _ = cl.reduced_pressure(self.eta)
        with np.errstate(divide="ignore", invalid="ignore"):
            Z = np.where(self.eta > 0, pz / self.eta, 1.0)
        self.m_over_eta = self.T * Z / alpha                   # = 1/w, smooth, T∞/α at m = 0
        h = np.empty_like(self.m)
        h[1:] = (self.m_over_eta[1:] - self.m_over_eta[0]) / self.m[1:]
        h[0] = (grid.D[0] @ self.m_over_eta)
        self._z_smooth = grid.integral_from_top(h)
        self._y_coeffs = grid.coefficients(y)
        self._eta_coeffs = grid.coefficients(self.eta)

    # -- node-independent evaluation --------------------------------------------------------

    def temperature(self, m):
        """T*(m) from the Chebyshev series of ln T*."""
        return np.exp(self.grid.evaluate(self._y_coeffs, m))

    def packing(self, m):
        """η(m) by the equation of state at the interpolated T*(m) (exact momentum integral)."""
        m = np.asarray(m, dtype=float)
        return self.problem.closure.packing(self.problem.alpha * m / self.temperature(m))

    def height(self, m):
        """z*(m); +inf at m = 0."""
        m = np.asarray(m, dtype=float)
        M = self.problem.mass
        with np.errstate(divide="ignore"):
            log = np.log(M / m)
        return self.m_over_eta[0] * log + self.grid.evaluate(self._z_smooth, m)

    def mass_above(self, z, iterations=60):
        """m(z*) (grains per unit area above z*, × π/6): Newton on ln m, dz/d ln m = −m/η."""
        z = np.atleast_1d(np.asarray(z, dtype=float))
        M = self.problem.mass
        zn = self.height(self.m[1:])
        # start from interpolation of ln m over the node heights (z decreasing with m)
        lm = np.interp(z, zn[::-1], np.log(self.m[1:])[::-1])
        lm = np.where(z <= 0, math.log(M), lm)
        for _ in range(iterations):
            m = np.exp(lm)
            r = self.height(m) - z
            T = self.temperature(m)
            eta = self.problem.closure.packing(self.problem.alpha * m / T)
            slope = -m / eta
            step = r / slope
            lm_new = np.minimum(lm - step, math.log(M))
            if np.max(np.abs(lm_new - lm)) < 1e-14:
                lm = lm_new
                break
            lm = lm_new
        return np.exp(lm)

    # -- figures ------------------------------------------------------------------------------

    @property
    def T0(self):
        return float(self.T[-1])

    @property
    def T_inf(self):
        return float(self.T[0])

    @property
    def phi0(self):
        return float(self.eta[-1])

    @property
    def base_gradient(self):
        """|dT*/dz*| at the base = C_φ η0 Fr/κ_c(η0) (Eq. 7.15), from the solution's y'(M)."""
        return float(self.phi0 * self.T0 * (self.grid.D[-1] @ self.y))

    @property
    def base_heat_flux(self):
        """q* = κ_c √T0 |dT*/dz*| at the base (the scaled heat flux into the bed)."""
        st = self.state
        return float(st["Q"][-1] * (self.grid.D[-1] @ self.y))

    @property
    def dissipation(self):
        """∫_0^∞ γ_c T*^{3/2} dz* = ∫_0^M (γ_c/η) T*^{3/2} dm."""
        return self.grid.integrate(self.state["S"])

    def density_maximum(self):
        """(m, η) at the density maximum; m = M when the maximum sits on the base."""
        from numpy.polynomial import chebyshev as C

        M, g = self.problem.mass, self.grid
        j = int(np.argmax(self.eta))
        dc = C.chebder(self._eta_coeffs)                      # dη/dt, same sign as dη/dm
        if j == self.eta.size - 1 and C.chebval(1.0, dc) >= 0.0:
            return M, self.phi0
        d2 = C.chebder(dc)
        t = g.t[j]
        for _ in range(50):
            t_new = min(max(t - C.chebval(t, dc) / C.chebval(t, d2), -1.0), 1.0)
            if abs(t_new - t) < 1e-15:
                t = t_new
                break
            t = t_new
        m = float(g.s_of_t(t))
        return m, float(self.packing(m))

    @property
    def z_max(self):
        m, _ = self.density_maximum()
        return 0.0 if m >= self.problem.mass else float(self.height(m))

    @property
    def phi_max(self):
        return self.density_maximum()[1]

    @property
    def z_centre_of_mass(self):
        """∫ z η dz / ∫ η dz = (1/M) ∫_0^M m/η dm."""
        return self.grid.integrate(self.m_over_eta) / self.problem.mass

    def profile(self, z):
        """(m, T*, η) at heights ``z``."""
        m = self.mass_above(z)
        T = self.temperature(m)
        return m, T, self.problem.closure.packing(self.problem.alpha * m / T)

    def mass_by_height(self, mass_fraction=1e-13, order=10):
        """∫_0^∞ η dz* by Gauss–Legendre (``order`` points) on the panels between the nodes'
        heights, up to the height below which all but ``mass_fraction`` of the grains lie, plus
        that isothermal dilute tail (η T∞/α at the top): an independent check of Eq. 7.14
        through the height map and the profile."""
        m_top = mass_fraction * self.problem.mass
        z_nodes = self.height(self.m[self.m > m_top])
        z_top = float(self.height(m_top))
        # above the highest node the dilute top: panels of one scale height T∞/α
        scale = self.T_inf / self.problem.alpha
        upper = np.arange(z_nodes.max(), z_top, scale)
        edges = np.unique(np.concatenate(([0.0], z_nodes, upper, [z_top])))
        x, w = np.polynomial.legendre.leggauss(order)
        half = 0.5 * np.diff(edges)
        z = (0.5 * (edges[:-1] + edges[1:])[:, None] + half[:, None] * x[None, :]).ravel()
        _, _, eta = self.profile(z)
        body = float(np.sum((half[:, None] * w[None, :]).ravel() * eta))
        _, _, eta_top = self.profile(edges[-1:])
        return body + float(eta_top[0]) * scale

    def resolution(self):
        """max |a_k| over the last quarter of the Chebyshev coefficients of ln T*, relative to
        max |ln T*| (the spectral tail: how well N nodes resolve the solution)."""
        a = np.abs(self._y_coeffs)
        tail = a[-max(2, a.size // 4):]
        return float(tail.max() / max(np.max(np.abs(self.y)), 1.0))


def map_parameter(problem: ColumnProblem, T_inf: float, layer_share: float = 0.05) -> float:
    """β of the node map (:class:`~granpetsc_column.chebyshev.Chebyshev`) for a top layer.

    At the dilute top the gas turns dense over a mass m ~ α⁻¹ T∞ (η ≈ αm/T∞ until excluded
    volume bites); the map gives that layer ``layer_share`` of the Chebyshev variable:
    sinh β/β = layer_share · M α/T∞ (β = 0 when the layer is not thin, and in the
    dilute limit, where η = αm/T never saturates)."""
    r = layer_share * problem.mass * problem.alpha / max(T_inf, 1e-300)
    if r <= 1.0 or problem.closure.dilute:       # no excluded volume: no layer
        return 0.0
    beta = math.log(2.0 * r) + 1.0
    for _ in range(50):                       # Newton on ln sinh β − ln β − ln r
        f = math.log(math.sinh(beta) / beta) - math.log(r)
        df = 1.0 / math.tanh(beta) - 1.0 / beta
        beta -= f / df
    return min(beta, 40.0)


#: Node counts tried by :func:`solve` when ``nodes`` is not fixed (after a 32-interval start).
AUTO_NODES = (48, 72, 108, 162, 243, 364, 546)
#: Spectral tail of ln T* (see :meth:`ColumnSolution.resolution`) accepted by :func:`solve`.
AUTO_RESOLUTION = 1e-11


def _newton_on(problem, grid, start, tol):
    y0 = np.log(start(grid.s))
    y, st, it, _ = newton(_Discrete(problem, grid), y0, tol=tol)
    return ColumnSolution(problem, grid, y, st, it)


def _continuation(problem, n, tol, name, factor, steps=12):
    """Walk to ``problem`` along ``name`` (``Fr`` or ``N_star``): find problem.name·factor^k that
    converges from the dilute closed form, then step back, each start the previous solution
    (T* scaled by the ratio of Fr, or stretched over the new mass M)."""
    value = getattr(problem, name)
    for k in range(1, steps + 1):
        easy = replace(problem, **{name: value * factor**k})
        try:
            sol = _newton_on(easy, Chebyshev(n, easy.mass), lambda m: dilute_temperature(easy, m), tol)
        except ColumnSolveError:
            continue
        for j in range(k - 1, -1, -1):
            target = replace(problem, **{name: value * factor**j})
            fr, stretch = target.Fr / sol.problem.Fr, sol.problem.mass / target.mass
            start = (lambda f, fr, st: (lambda m: fr * f(np.asarray(m) * st)))(sol.temperature, fr, stretch)
            sol = _newton_on(target, Chebyshev(n, target.mass), start, tol)
        return sol
    raise ColumnSolveError(f"no converging {name} found for the continuation")


def _coarse(problem, start, n, tol):
    """Unmapped solve on ``n`` nodes from ``start``; if Newton fails, continuation in Fr (from
    larger Fr, a hotter bed) and then in N* (from a lighter bed)."""
    try:
        return _newton_on(problem, Chebyshev(n, problem.mass), start, tol)
    except ColumnSolveError as exc:
        first = exc
    for name, factor in (("Fr", 4.0), ("N_star", 0.7)):
        try:
            return _continuation(problem, n, tol, name, factor)
        except ColumnSolveError:
            continue
    raise first


def _coarsen(problem, sol, tol):
    """The smallest node count of 32 and :data:`AUTO_NODES` below ``sol``'s that its own Chebyshev
    series says would resolve (coefficients from 3n/4 on below the tail tolerance), re-solved
    there from ``sol``; ``sol`` itself if none (a sweep must not keep a neighbour's large grid)."""
    a = np.abs(sol._y_coeffs) / max(np.max(np.abs(sol.y)), 1.0)
    for n in (32, *AUTO_NODES):
        if n >= sol.grid.n:
            break
        if a[(3 * n) // 4:].max() < AUTO_RESOLUTION:
            try:
                small = _newton_on(problem, Chebyshev(n, problem.mass, sol.grid.beta),
                                   sol.temperature, tol)
            except ColumnSolveError:
                return sol
            return small if small.resolution() < AUTO_RESOLUTION else sol
    return sol


def solve(problem: ColumnProblem, nodes=None, tol=1e-11, initial=None):
    """Solve the column (Newton on mapped Chebyshev collocation, see the module docstring).

    With ``initial`` and automatic nodes, first Newton on the neighbour's grid and map: done if
    that converges and resolves.  Otherwise, stages: an unmapped coarse solve (48 nodes; continuation in Fr if Newton fails) from
    ``initial`` (a :class:`ColumnSolution`, e.g.
    a sweep neighbour; its T*(m/M) stretched to this M and scaled by the ratio of Fr) or the dilute closed form; then the
    map is chosen between β = 0 and the top-layer β of :func:`map_parameter` by the smaller
    spectral tail on 73 nodes; then ``nodes`` if fixed, else :data:`AUTO_NODES` in turn until the tail of
    ln T* is below :data:`AUTO_RESOLUTION`.  Returns the :class:`ColumnSolution`
    (``iterations`` summed over the stages); :class:`ColumnSolveError` if Newton fails.
    """
    if initial is not None:                     # stretched over M, scaled as T* ~ Fr (Table 7-1)
        scale, fr = initial.problem.mass / problem.mass, problem.Fr / initial.problem.Fr
        start = (lambda f: (lambda m: fr * f(np.asarray(m) * scale)))(initial.temperature)
    else:
        start = lambda m: dilute_temperature(problem, m)  # noqa: E731
    sizes = [int(nodes)] if nodes else list(AUTO_NODES)
    if initial is not None and not nodes:      # a neighbour's grid and map usually fit as they are
        try:
            sol = _newton_on(problem, Chebyshev(initial.grid.n, problem.mass, initial.grid.beta),
                             start, tol)
        except ColumnSolveError:
            sol = None
        if sol is not None and sol.resolution() < AUTO_RESOLUTION:
            return _coarsen(problem, sol, tol)
    coarse = _coarse(problem, start, min(sizes[0], 32), tol)
    if (not nodes and coarse.resolution() < AUTO_RESOLUTION
            and map_parameter(problem, coarse.T_inf) == 0.0):
        return coarse                          # resolved on 33 nodes and no thin top layer
    total = coarse.iterations
    best = None
    if not nodes:                      # compare the maps where the tail is a fair measure
        sizes = [n for n in sizes if n >= 72]
    for beta in sorted({0.0, map_parameter(problem, coarse.T_inf)}):
        try:
            sol = _newton_on(problem, Chebyshev(sizes[0], problem.mass, beta), coarse.temperature, tol)
        except ColumnSolveError:
            continue
        total += sol.iterations
        if best is None or sol.resolution() < best.resolution():
            best = sol
    if best is None:
        raise ColumnSolveError(f"Newton failed on {sizes[0] + 1} nodes from the coarse solution")
    sol = best
    for n in sizes[1:]:
        if sol.resolution() < AUTO_RESOLUTION:
            break
        sol = _newton_on(problem, Chebyshev(n, problem.mass, sol.grid.beta), sol.temperature, tol)
        total += sol.iterations
    sol.iterations = total
    return sol
