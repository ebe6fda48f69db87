"""The chapter-7 scaled column (issue 12 part 1): verification of granpetsc_column's solver.

Every check is independent of the way the solver works: the dilute closed form, Eq. 7.14 by
quadrature in height, the z-form equations 7.12–7.13 integrated by an ODE solver from the base,
the energy budget, the closures against the Jenkins–Richman plugin, the exact π/6 map between the
two gravity variants, grid and tolerance convergence, and the limits of Table 7-1.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from granpetsc_closures.jenkins_richman import JenkinsRichman
from granpetsc_column.closures import KAPPA_C0, PI32, ColumnClosure
from granpetsc_column.scaling import LIMITS, fit_limit
from granpetsc_column.solver import ColumnProblem, dilute_closed_form, dilute_temperature, solve

DILUTE = ColumnClosure(dilute=True)
ENSKOG = ColumnClosure(collisional=24.0)

#: The thesis's profile cases (Figs. 7.2–7.11).
PROFILE_CASES = [(0.3, 0.25), (1.0, 4.0), (2.0, 25.0), (3.0, 36.0), (3.7, 36.0)]


# ----------------------------------------------------------------------------- dilute limit


@pytest.mark.parametrize("N_star, Fr, a, gravity", [
    (0.3, 0.25, 0.0, "physical"), (1.0, 4.0, 5.31, "physical"), (2.0, 25.0, 4.14, "literal"),
    (3.0, 36.0, 5.97, "physical"), (3.0, 1.44, 5.31, "literal"), (0.3, 361.0, 5.31, "physical"),
])
def test_dilute_limit_matches_bessel_closed_form(N_star, Fr, a, gravity):
    """χ = 1, no excluded volume: √T* = A I0(λm), λ² = 36/(π^{3/2} κ_c0), to 1e-8."""
    p = ColumnProblem(N_star, Fr, a, gravity=gravity, closure=DILUTE)
    sol = solve(p)
    t0, lam = dilute_closed_form(p)
    assert lam**2 == pytest.approx(36.0 / (PI32 * 75.0 / (64.0 * math.sqrt(math.pi))), rel=1e-15)
    m = np.linspace(0.0, p.mass, 97)                       # off the collocation nodes
    exact = dilute_temperature(p, m)
    assert np.max(np.abs(sol.temperature(m) / exact - 1.0)) < 1e-8
    assert sol.T0 == pytest.approx(t0, rel=1e-10)
    # dilute density is η = α m/T* exactly, and the base condition κ_c0 dT/dm = C_φ Fr holds
    assert np.allclose(sol.packing(m), p.alpha * m / exact, rtol=1e-8, atol=0)
    assert KAPPA_C0 * sol.base_gradient / sol.phi0 == pytest.approx((1 + a * sol.phi0) * Fr, rel=1e-9)


# ----------------------------------------------------------------------------- conservation


@pytest.mark.parametrize("gravity", ["physical", "literal"])
@pytest.mark.parametrize("N_star, Fr", PROFILE_CASES + [(10.0, 36.0), (10.0, 0.25)])
def test_mass_by_height_quadrature(N_star, Fr, gravity):
    """Eq. 7.14, ∫_0^∞ η dz* = N*π/6, by Gauss–Legendre in z* through the height map: 1e-10."""
    p = ColumnProblem(N_star, Fr, 5.31, gravity=gravity)
    sol = solve(p)
    assert abs(sol.mass_by_height() / p.mass - 1.0) < 1e-10


@pytest.mark.parametrize("N_star, Fr", PROFILE_CASES + [(10.0, 36.0)])
def test_energy_budget_and_boundary_conditions(N_star, Fr):
    """Base heat flux = ∫ γ_c T*^{3/2} dz*; Eq. 7.15 at the base; p_c T* = m integrated (7.12)."""
    p = ColumnProblem(N_star, Fr, 5.31)
    sol = solve(p)
    assert sol.base_heat_flux == pytest.approx(sol.dissipation, rel=1e-10)
    eta0, T0 = sol.phi0, sol.T0
    kap, _ = p.closure.conductivity(eta0)
    chi, _ = p.closure.chi(eta0)
    assert kap * sol.base_gradient == pytest.approx((1 + 5.31 * eta0 * chi) * eta0 * Fr, rel=1e-10)
    pz, _ = p.closure.reduced_pressure(eta0)
    assert pz * T0 == pytest.approx(p.mass, rel=1e-12)


@pytest.mark.parametrize("N_star, Fr, gravity", [(1.0, 4.0, "physical"), (3.0, 36.0, "literal"),
                                                 (2.0, 1.44, "physical")])
def test_z_form_equations_integrated_from_the_base(N_star, Fr, gravity):
    """Integrate d(ηZT)/dz = −αη and d/dz(κ_c√T dT/dz) = γ_c T^{3/2} (Eq. 7.12–7.13) upward from
    the solution's base state with an ODE solver; T*(z), η(z) must match the profile."""
    p = ColumnProblem(N_star, Fr, 5.31, gravity=gravity)
    sol, cl = solve(p), p.closure

    def rhs(z, u):
        P, T, q = u                          # P = ηZ(η)T (reduced pressure), q = κ_c √T dT/dz
        eta = float(cl.packing(P / T))
        kap, _ = cl.conductivity(eta)
        s, _ = cl.dissipation_per_eta(eta)
        return [-p.alpha * eta, q / (kap * math.sqrt(T)), s * eta * T**1.5]

    z = np.linspace(0.0, sol.z_centre_of_mass, 9)
    u0 = [p.alpha * p.mass, sol.T0, -sol.base_heat_flux]
    ode = solve_ivp(rhs, (0.0, z[-1]), u0, t_eval=z, method="DOP853", rtol=1e-12, atol=1e-14)
    assert ode.success
    _, T, eta = sol.profile(z)
    assert np.max(np.abs(ode.y[1] / T - 1.0)) < 1e-7
    assert np.max(np.abs(np.array([cl.packing(P / t) for P, t in zip(ode.y[0], ode.y[1])]).ravel()
                         / eta - 1.0)) < 1e-7


# ----------------------------------------------------------------------------- closures, variants


@pytest.mark.parametrize("eta", [0.01, 0.1, 0.3, 0.45])
def test_closures_against_jenkins_richman(eta):
    """Eq. 7.6–7.8 with d = m = 1 are the Jenkins–Richman p, κ, Γ (granpetsc_closures) per unit
    mass: 'enskog' κ_c is JR's; 'printed' adds 48η²χ/π^{3/2} (72 instead of 24)."""
    e, theta = 0.9, 1.7
    jr = JenkinsRichman(restitution=e, diameter=1.0, particle_density=6.0 / math.pi,
                        g0="carnahan_starling")
    k = jr.coefficients(np.array(eta), np.array(theta))
    chi, _ = ENSKOG.chi(eta)
    assert ENSKOG.conductivity(eta)[0] == pytest.approx(k["kappa"] / math.sqrt(theta), rel=1e-12)
    printed = ColumnClosure().conductivity(eta)[0]
    assert printed - ENSKOG.conductivity(eta)[0] == pytest.approx(48 * eta**2 * chi / PI32, rel=1e-12)
    gamma = 1.5 * (6.0 / math.pi) * eta * theta * k["zeta0"]         # Γ = (3/2) ρ θ ζ0
    assert ENSKOG.dissipation_per_eta(eta)[0] * eta == pytest.approx(
        gamma / ((1 - e**2) * theta**1.5), rel=1e-12)
    # p = ρθ(1 + 2(1+e)ηχ) → η(1 + 4ηχ) at e = 1 (Eq. 7.6 × π/6)
    elastic = JenkinsRichman(restitution=1.0, diameter=1.0, particle_density=6.0 / math.pi,
                             g0="carnahan_starling").coefficients(np.array(eta), np.array(theta))
    assert ENSKOG.reduced_pressure(eta)[0] == pytest.approx(elastic["p"] * math.pi / 6 / theta, rel=1e-12)


def test_closure_derivatives_and_inversion():
    cl = ColumnClosure()
    eta = np.linspace(0.01, 0.9, 40)
    h = 1e-6
    for f in (cl.chi, cl.reduced_pressure, cl.conductivity, cl.dissipation_per_eta):
        v, dv = f(eta)
        fd = (f(eta + h)[0] - f(eta - h)[0]) / (2 * h)
        assert np.allclose(dv, fd, rtol=1e-7)
    P = np.concatenate(([0.0], np.logspace(-10, 8, 60)))
    back = cl.packing(P)
    assert back[0] == 0.0 and np.all((back >= 0) & (back < 1))
    assert np.allclose(cl.reduced_pressure(back[1:])[0], P[1:], rtol=1e-12, atol=0)


@pytest.mark.parametrize("N_star, Fr", [(1.0, 4.0), (3.0, 36.0), (2.0, 1.44)])
def test_literal_gravity_is_physical_with_gravity_times_pi_over_6(N_star, Fr):
    """Scaling Eq. 7.12–7.15: T*_literal(N*, Fr) = (π/6) T*_physical(N*, 6Fr/π), same η(z*)."""
    alpha = math.pi / 6
    lit = solve(ColumnProblem(N_star, Fr, 5.31, gravity="literal"))
    phys = solve(ColumnProblem(N_star, Fr / alpha, 5.31, gravity="physical"))
    z = np.linspace(0.0, 2 * phys.z_centre_of_mass, 7)
    _, T_l, eta_l = lit.profile(z)
    _, T_p, eta_p = phys.profile(z)
    assert np.allclose(T_l, alpha * T_p, rtol=1e-9)
    assert np.allclose(eta_l, eta_p, rtol=1e-9)
    assert lit.z_max == pytest.approx(phys.z_max, rel=1e-8, abs=1e-10)


def test_variants_change_the_answer():
    """The two printed defects matter: each variant moves T0* (by more than 1 %)."""
    base = solve(ColumnProblem(3.0, 36.0, 5.31)).T0
    lit = solve(ColumnProblem(3.0, 36.0, 5.31, gravity="literal")).T0
    ens = solve(ColumnProblem(3.0, 36.0, 5.31, closure=ENSKOG)).T0
    assert abs(lit / base - 1) > 0.01 and abs(ens / base - 1) > 0.01


# ----------------------------------------------------------------------------- convergence


@pytest.mark.parametrize("N_star, Fr", [(1.0, 4.0), (3.7, 36.0), (10.0, 36.0)])
def test_node_convergence(N_star, Fr):
    """Fixed node counts converge spectrally to the automatic solution (T0*, T∞*, z*_max)."""
    p = ColumnProblem(N_star, Fr, 5.31)
    ref = solve(p, nodes=400)
    errors = []
    for n in (24, 48, 96, 192):
        s = solve(p, nodes=n)
        errors.append(max(abs(s.T0 / ref.T0 - 1), abs(s.T_inf / ref.T_inf - 1),
                          abs(s.z_centre_of_mass / ref.z_centre_of_mass - 1)))
    assert errors[-1] < 1e-9
    assert all(b < a or b < 1e-12 for a, b in zip(errors, errors[1:])), errors
    auto = solve(p)
    assert auto.T0 == pytest.approx(ref.T0, rel=1e-9)
    assert auto.T_inf == pytest.approx(ref.T_inf, rel=1e-8)


def test_tolerance_convergence():
    p = ColumnProblem(3.0, 36.0, 5.31)
    loose, tight = solve(p, nodes=96, tol=1e-4), solve(p, nodes=96, tol=1e-12)
    assert loose.T0 == pytest.approx(tight.T0, rel=1e-4)
    assert solve(p, nodes=96, tol=1e-9).T0 == pytest.approx(tight.T0, rel=1e-9)


def test_neighbour_start_gives_the_same_solution():
    """A sweep starts from its neighbour: the answer must not depend on the start."""
    p = ColumnProblem(3.0, 36.0, 5.31)
    neighbour = solve(ColumnProblem(2.5, 30.0, 5.31))
    assert solve(p, initial=neighbour).T0 == pytest.approx(solve(p).T0, rel=1e-10)


def test_continuation_reaches_a_cold_dense_bed():
    """Fr far below the thesis's range: Newton from the dilute start fails, continuation in Fr
    gets there; the answer still balances energy."""
    sol = solve(ColumnProblem(10.0, 0.01, 5.31))
    assert sol.phi0 > 0.8 and sol.base_heat_flux == pytest.approx(sol.dissipation, rel=1e-9)


# ----------------------------------------------------------------------------- Table 7-1


@pytest.mark.parametrize("row", LIMITS, ids=lambda r: f"{r['quantity']}-vs-{r['vary']}-{r['regime']}")
def test_table_7_1_limits(row):
    """Exponents fitted over a sweep deep in each limit of Table 7-1 (granpetsc_column.scaling).
    Where the model departs from the table (``model_agrees`` False) the departure is asserted, so
    that a change in it is noticed: η_max saturates in a Carnahan–Starling block instead of
    ∝ N*/Fr, and T0/T∞ grows exponentially with N* instead of ∝ N*."""
    fit = fit_limit(row)
    if row["model_agrees"]:
        assert fit["within_tolerance"], fit
    elif row["quantity"] == "phi_max":
        assert abs(fit["exponent"]) < 0.1, fit
    else:
        assert fit["exponent"] > 3.0, fit
