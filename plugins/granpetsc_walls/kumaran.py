"""Kumaran's (1998) vibrating-base energy input, thesis Eq. 5.4, for comparison (ch. 5, Fig. 5.15)."""

import numpy as np

from granpetsc_walls.vibrating import VibratingBaseWall


class KumaranWall(VibratingBaseWall):
    """Flat vibrating wall with Kumaran's energy integral (thesis Eq. 5.4, dimensionless):

        I_e* = 4 T0* (1 + e_w)² V*² + 2(e_w² − 1) T0*²,   T0* = θ/(g d), V* = V/√(g d),

    i.e. I_e = 4θ(1 + e_w)²V² − 2(1 − e_w²)θ² [m⁴/s⁴] with θ the wall (base) temperature [m²/s²]
    and V the wall's rms velocity [m/s] (V² its mean square, as in Richman's Eq. 3.34), and the
    flux into the gas (Eq. 5.3 in pressure form, :class:`~granpetsc_walls.vibrating.VibratingBaseWall`)

        J = P I_e/(4√(2π) θ^{3/2}) = P [4(1 + e_w)²V²/√θ − 2(1 − e_w²)√θ]/(4√(2π))   [W/m²].

    Thesis typo (line 941): Eq. 5.4 prints the second term as 2(e² − 1)T_0; I_e* = I_e/(g d)² is
    of order (velocity)⁴, so it is 2(e² − 1)T_0² (with T_0 alone the wall law would depend on g).
    At e_w = 1 the input term is the small-V limit of Richman and Warr–Huntley (16 θ V²); the
    corrected loss term, kept with the thesis's coefficient 2, is half the static-wall loss of the
    kinetic theory in the same normalisation (Warr–Huntley at V = 0: −4(1 − e_w²)θ²,
    :mod:`granpetsc_walls.warr_huntley`); the thesis's Fig. 5.15 text gives no values to tell
    which it plotted.

    The law is an expansion for V ≪ √θ: it removes energy (I_e < 0) once
    θ > 2(1 + e_w)V²/(1 − e_w), as the thesis warns (line 944; line 315 says the opposite), and
    diverges as θ → 0 (J ∝ P/√θ).
    Parameters: ``restitution`` e_w, ``rms_velocity`` V (else the forcing's), ``base_pressure``.
    """

    name = "kumaran"
    label = "Kumaran"

    def energy_integral(self, theta, rms_velocity=None):
        """I_e = 4θ(1 + e)²V² − 2(1 − e²)θ² [m⁴/s⁴] (Eq. 5.4, corrected); θ [m²/s²]."""
        theta = np.asarray(theta, dtype=float)
        e = self.restitution
        v2 = (self.rms_velocity if rms_velocity is None else rms_velocity) ** 2
        return 4.0 * theta * (1.0 + e) ** 2 * v2 - 2.0 * (1.0 - e * e) * theta ** 2
