"""Reference scales: the solver works in units of grain diameter d, gravity g and solid density ρ_p.

Lengths / d, velocities / √(g d), time / √(d/g), θ / (g d) (= T*), ρ / ρ_p (= φ), stresses / (ρ_p g d),
viscosities and conductivities / (ρ_p d √(g d)), energy fluxes / (ρ_p (g d)^{3/2}).
"""

from dataclasses import dataclass
import math

from granpetsc.constants import GRAVITY


@dataclass(frozen=True)
class Scales:
    """Conversion factors between SI and the solver's scaled units."""

    diameter: float          # m
    particle_density: float  # kg/m^3
    gravity: float = GRAVITY

    @property
    def length(self):
        return self.diameter

    @property
    def velocity(self):
        return math.sqrt(self.gravity * self.diameter)

    @property
    def time(self):
        return math.sqrt(self.diameter / self.gravity)

    @property
    def theta(self):
        return self.gravity * self.diameter

    @property
    def pressure(self):
        return self.particle_density * self.gravity * self.diameter

    @property
    def viscosity(self):
        return self.particle_density * self.diameter * self.velocity

    @property
    def heat_flux(self):
        return self.particle_density * self.velocity ** 3

    @property
    def rate(self):
        return 1.0 / self.time

    @property
    def grain_volume(self):
        """Volume of one grain in scaled units (d = 1): π/6."""
        return math.pi / 6.0
