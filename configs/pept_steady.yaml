# Thesis §3.6 (SSM-Jenkins): the PEPT bed of Wildman, Martin et al. (2005), steady state.
# 700 glass spheres (d = 5 mm, ρ_p = 2500 kg/m³, e = 0.91) in a cylinder of R = 70 mm, L = 300 mm,
# vibrated at 50 Hz with V_b* = V_rms/√(g d) = 1.54, i.e. V_rms = 0.341 m/s. Steady model: a
# Richman vibrating base (Eq. 3.34, e_b = 0.91: the thesis gives none, glass on glass assumed), a
# Richman-type side wall with V_h = 0 (Eq. 3.36; e_w = 0.68, identical to Jenkins–Louge), J = 0 at
# the top. The thesis's checks: profiles at r* = 0.72 and a convection roll that appears only with
# an inelastic side wall.
# The base flux takes the bed's weight as its pressure, P = N_g m g/(π R²) (Eq. 3.35; base_pressure
# auto = weight on a steady base; `local` was the only choice before issue 11).
model: kinetic_rz
grains: {count: 700, diameter: 5.0e-3, density: 2500.0, restitution: 0.91}
cell: {radius: 70.0e-3, height: 300.0e-3}
walls:
  base: {model: richman, restitution: 0.91, rms_velocity: 0.341}
  side: {model: jenkins_louge, restitution: 0.68}
  lid: {model: adiabatic}
forcing: {model: none}
closure: {model: jenkins_richman, g0: carnahan_starling_torquato}
numerics:
  grid: [14, 60]
  cycles: 60
  min_cycles: 4
  periodic_tol: 1.0e-4
  initial_temperature: 0.05
