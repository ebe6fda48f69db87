"""Garzó–Dufty (1999) constitutive relations, thesis Eq. 3.10–3.30 as corrected by closures.md §5.

Navier–Stokes transport coefficients of a dense gas of smooth inelastic hard spheres from the Enskog
equation solved by a Chapman–Enskog expansion about the homogeneous cooling state (first Sonine
approximation), valid for any restitution 0 < e ≤ 1, not only near-elastic grains.  θ is the granular
temperature per unit mass (m²/s², the thesis's T); χ = g0(φ) from
:mod:`granpetsc_closures.radial_distribution`.

The thesis's Eq. 3.15–3.26 are written in GD99's reduced density n* = nd³ and have transcription
errors (closures.md §5 lists them); this module implements closures.md §5 item by item, and where the
thesis and closures.md disagree closures.md is followed.  Item numbers below are closures.md §5, the
equation numbers the thesis's counterparts:

====  =========================================================  ==============
§5    quantity                                                   thesis
====  =========================================================  ==============
1     c*, fourth cumulant of the homogeneous cooling state        Eq. 3.13
2     p*, reduced pressure                                        Eq. 3.10
3     ζ0*, zeroth-order cooling rate                              Eq. 3.14, 3.27
4, 5  ν_η*, ν_κ*, collision frequencies                           Eq. 3.17, 3.21
6     λ*, bulk viscosity                                          Eq. 3.18
7     η_k*, η*, shear viscosity                                   Eq. 3.15, 3.16
8, 9  κ_k*, κ*, thermal conductivity                              Eq. 3.19, 3.20, 3.22
10    μ_k*, μ*, Dufour-like coefficient (Φ = φ ∂ln χ/∂φ)          Eq. 3.23–3.26
11    ζ_U, ĉ_D, λ_c, ν_γ*, first-order cooling coefficient        Eq. 3.28–3.30
12    dimensional coefficients                                    Eq. 3.11, 3.12
====  =========================================================  ==============

At e = 1 the closure reduces exactly to Jenkins–Richman (:mod:`granpetsc_closures.jenkins_richman`)
for p, η, λ_b and κ, and μ* = ζ0* = ζ_U = 0.
"""

import math

import numpy as np

from .base import KineticClosure

_SQRT_PI = math.sqrt(math.pi)
#: η0 = (5√π/96) ρ_p d √θ (closures.md §1)
_ETA0 = 5.0 * _SQRT_PI / 96.0


def c_star(e):
    """Fourth cumulant of the homogeneous cooling state (closures.md §5.1, thesis Eq. 3.13).

    c* = 32(1 − e)(1 − 2e²)/[81 − 17e + 30e²(1 − e)]; zero at e = 1 and at e = 1/√2.
    """
    return 32.0 * (1.0 - e) * (1.0 - 2.0 * e * e) / (81.0 - 17.0 * e + 30.0 * e * e * (1.0 - e))


class GarzoDufty(KineticClosure):
    """Garzó–Dufty closure (closures.md §5, thesis Eq. 3.10–3.30).

    Parameters (SI): ``restitution`` e, 0 < e ≤ 1; ``diameter`` d [m] > 0; ``particle_density``
    ρ_p [kg/m³] > 0; ``g0`` name of the radial distribution function (``"carnahan_starling"`` or
    ``"carnahan_starling_torquato"``, thesis Eq. 3.5, the default), or a callable
    ``phi -> (chi, dchi_dphi)``.  The analytic dχ/dφ of the g0 function enters μ through
    Φ = φ ∂ln χ/∂φ = φχ'/χ (for the default g0 Φ jumps at φ = 0.49 with dχ/dφ, so μ_φ does too).

    ``zero_terms``: for e < 1 every term is active (``frozenset()``, the class default).  For an
    elastic closure (e == 1) μ* and ζ_U vanish identically (§5 last line), are returned as exact
    zeros, and the instance declares ``zero_terms = frozenset({"mu_phi", "zeta_U"})`` so the core
    can skip them, as for Jenkins–Richman.  ζ0 is then zero as well (no declaration: the core keeps
    the ζ0 term for every closure).

    Dufour-like term.  μ_φ = θκ0μ*/φ diverges as 1/φ in the dilute limit (μ* stays finite), and is
    ``inf`` at φ = 0 when e < 1.  :meth:`coefficients` returns it as defined (``mu_phi``, for
    q = −κ∇θ − μ_φ∇φ) *and* the reduced ``mu_star`` = φμ_φ/(θκ0) so that the core can write the flux
    as −θκ0μ*∇ln φ (closures.md §2, §7) with a φ floor inside the logarithm only.
    """

    name = "garzo_dufty"
    #: Terms that are identically zero for this closure; the core may skip them (see class doc).
    zero_terms = frozenset()

    def __init__(self, restitution, diameter, particle_density, g0="carnahan_starling_torquato"):
        super().__init__(restitution, diameter, particle_density, g0)
        e = self.restitution
        #: Elastic grains: μ* = ζ0* = ζ_U = 0 exactly (closures.md §5, last line).
        self.elastic = e == 1.0
        if self.elastic:
            self.zero_terms = frozenset({"mu_phi", "zeta_U"})
        #: c* of closures.md §5.1 (a function of e only).
        self.c_star = 0.0 if self.elastic else c_star(e)

    # ------------------------------------------------------------------ reduced (§5.1–5.11)
    def reduced(self, phi):
        """Reduced coefficients of closures.md §5.1–5.11 (functions of φ only; §1 definitions).

        Keys: ``p_star`` = p/(ρθ) (§5.2); ``eta_star`` = η/η0 (§5.7); ``lambda_star`` = λ_b/η0
        (§5.6); ``kappa_star`` = κ/κ0 (§5.9); ``mu_star`` = φμ_φ/(θκ0) (§5.10); ``zeta0_star`` =
        ζ0/ν0 (§5.3); ``zeta_U`` (§5.11, dimensionless); ``chi``; and the kinetic parts
        ``eta_k_star``, ``kappa_k_star``, ``mu_k_star``.  η0 = (5√π/96)ρ_p d√θ, κ0 = (15/4)η0,
        ν0 = (96/5)(φ/d)√(θ/π).  Finite as φ → 0 (η*, κ*, μ* tend to the BDKS98 dilute values).
        """
        phi = np.asarray(phi, dtype=float)
        e = self.restitution
        cs = self.c_star
        chi, dchi = self.chi(phi)
        chi = np.array(np.broadcast_to(chi, phi.shape), dtype=float)
        dchi = np.array(np.broadcast_to(dchi, phi.shape), dtype=float)
        ope = 1.0 + e
        ome = 1.0 - e
        G = phi * chi
        with np.errstate(divide="ignore", invalid="ignore"):
            # §5.2 (Eq. 3.10)
            p_star = 1.0 + 2.0 * ope * G
            # §5.3 (Eq. 3.14)
            zeta0 = (5.0 / 12.0) * chi * (1.0 - e * e) * (1.0 + 3.0 * cs / 32.0)
            # §5.4, §5.5 (Eq. 3.17, 3.21)
            nu_eta = chi * (1.0 - 0.25 * ome * ome) * (1.0 - cs / 64.0)
            nu_kappa = (chi / 3.0) * ope * (1.0 + (33.0 / 16.0) * ome + (19.0 - 3.0 * e) * cs / 1024.0)
            # §5.6 (Eq. 3.18)
            lam = (128.0 / (5.0 * math.pi)) * phi * G * ope * (1.0 - cs / 32.0)
            # §5.7 (Eq. 3.15, 3.16)
            eta_k = (1.0 - 0.4 * ope * (1.0 - 3.0 * e) * G) / (nu_eta - 0.5 * zeta0)
            eta = eta_k * (1.0 + 0.8 * G * ope) + 0.6 * lam
            # §5.8 (Eq. 3.19, 3.22 with the collisional term inside the bracket)
            kappa_k = (
                (2.0 / 3.0)
                * (
                    1.0
                    + 0.5 * (1.0 + p_star) * cs
                    + 0.6 * G * ope * ope * (2.0 * e - 1.0 + (0.5 * ope - 5.0 / (3.0 * ope)) * cs)
                )
                / (nu_kappa - 2.0 * zeta0)
            )
            # §5.9 (Eq. 3.20)
            kappa = kappa_k * (1.0 + 1.2 * G * ope) + (256.0 / (25.0 * math.pi)) * phi * G * ope * (
                1.0 + 7.0 * cs / 32.0
            )
            if self.elastic:
                zeros = np.zeros(phi.shape)
                mu_k, mu, zeta_U = zeros, zeros.copy(), zeros.copy()
            else:
                # §5.10 (Eq. 3.23–3.26), Φ = φ ∂ln χ/∂φ
                Phi = phi * dchi / chi
                mu_k = (2.0 / (2.0 * nu_kappa - 3.0 * zeta0)) * (
                    (1.0 + Phi) * zeta0 * kappa_k
                    + (p_star + 2.0 * ope * phi * (chi + phi * dchi)) * cs / 3.0
                    - 0.8 * G * (1.0 + 0.5 * Phi) * ope
                    * (e * ome + 0.25 * (4.0 / 3.0 + e * ome) * cs)
                )
                mu = mu_k * (1.0 + 1.2 * G * ope)
                # §5.11 (Eq. 3.28–3.30, numerator of ĉ_D restored, brackets as in GD99)
                lambda_c = 0.375 * ope * (
                    ome * (5.0 * e * e + 4.0 * e - 1.0)
                    + (cs / 12.0) * (159.0 * e + 3.0 * e * e - 19.0 - 15.0 * e**3)
                )
                nu_gamma = (ope / 48.0) * chi * (
                    128.0 - 96.0 * e + 15.0 * e * e - 15.0 * e**3
                    + (cs / 64.0) * (15.0 * e**3 - 15.0 * e * e + 498.0 * e - 434.0)
                )
                c_D = ((4.0 / 15.0) * lambda_c * G + (p_star - 1.0) * (2.0 / 3.0 - e) * cs) / (
                    0.5 * zeta0
                    + nu_gamma
                    + (5.0 * cs / 64.0) * (1.0 + 3.0 * cs / 64.0) * chi * (1.0 - e * e)
                )
                zeta_U = -ome * (p_star - 1.0) + (5.0 / 32.0) * (1.0 - e * e) * (
                    1.0 + 3.0 * cs / 64.0
                ) * chi * c_D
        out = {
            "p_star": p_star,
            "eta_star": eta,
            "lambda_star": lam,
            "kappa_star": kappa,
            "mu_star": mu,
            "zeta0_star": zeta0,
            "zeta_U": zeta_U,
            "chi": chi,
            "eta_k_star": eta_k,
            "kappa_k_star": kappa_k,
            "mu_k_star": mu_k,
        }
        return {k: np.array(np.broadcast_to(v, phi.shape), dtype=float) for k, v in out.items()}

    # ------------------------------------------------------------------ dimensional (§5.12)
    def coefficients(self, phi, theta):
        """Transport coefficients at packing fraction φ and temperature θ [m²/s²].

        φ and θ are broadcast against each other; every returned array has the broadcast shape.
        Keys (closures.md §5.12, thesis Eq. 3.11, 3.12), ρ = ρ_p φ, η0 = (5√π/96)ρ_p d√θ,
        κ0 = (15/4)η0, ν0 = (96/5)(φ/d)√(θ/π), starred values from :meth:`reduced`:

        - ``p``        [Pa]       p = ρθp*
        - ``eta``      [Pa s]     η = η0η*
        - ``lambda_b`` [Pa s]     λ_b = η0λ*
        - ``kappa``    [kg/(m s)] κ = κ0κ*, for q = −κ∇θ − μ_φ∇φ
        - ``mu_phi``   [kg m/s³]  μ_φ = θκ0μ*/φ — ∝ 1/φ as φ → 0, ``inf`` at φ = 0 if e < 1
        - ``mu_star``  [-]        μ* = φμ_φ/(θκ0), finite: the core forms −θκ0μ*∇ln φ from it
        - ``zeta0``    [1/s]      ζ0 = ν0ζ0*;  Γ0 = (3/2)ρθζ0 = (144/5)ρ_pφ²θ^{3/2}ζ0*/(d√π)
        - ``zeta_U``   [-]        ζ_U (cooling rate ζ = ζ0 + ζ_U∇·u)
        - ``chi``      [-]        g0(φ)
        """
        phi, theta = np.broadcast_arrays(np.asarray(phi, dtype=float), np.asarray(theta, dtype=float))
        d = self.diameter
        r = self.reduced(phi)
        sqrt_theta = np.sqrt(theta)
        eta0 = _ETA0 * self.particle_density * d * sqrt_theta
        kappa0 = 3.75 * eta0
        nu0 = (96.0 / 5.0) * (phi / d) * sqrt_theta / _SQRT_PI
        with np.errstate(divide="ignore", invalid="ignore"):
            if self.elastic:
                mu_phi = np.zeros(phi.shape)
            else:
                mu_phi = theta * kappa0 * r["mu_star"] / phi
        out = {
            "p": self.particle_density * phi * theta * r["p_star"],
            "eta": eta0 * r["eta_star"],
            "lambda_b": eta0 * r["lambda_star"],
            "kappa": kappa0 * r["kappa_star"],
            "mu_phi": mu_phi,
            "mu_star": r["mu_star"],
            "zeta0": nu0 * r["zeta0_star"],
            "zeta_U": r["zeta_U"],
            "chi": r["chi"],
        }
        # 0-d arrays, never numpy scalars; zeta_U, mu_star and chi broadcast to θ's shape too
        return {k: np.array(np.broadcast_to(v, phi.shape), dtype=float) for k, v in out.items()}
