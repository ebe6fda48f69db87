# The PEPT bed (thesis §3.6, configs/pept_steady.yaml) as a 1-D column (model kinetic_z): 700 glass
# spheres (d = 5 mm, ρ_p = 2500 kg/m³, e = 0.91) over the cross-section of the R = 70 mm cylinder,
# a Richman vibrating base (Eq. 3.34, e_b = 0.91, V_rms = 0.341 m/s: V_b* = 1.54), an adiabatic
# lid at 60 d. No side wall: the column is the laterally uniform cell without side losses (the 2-D
# model with walls.side {model: adiabatic, slip: true} on [nr, 120] gives the same profiles).
# Steady: solved by the Newton/pseudo-transient steady solver.
model: kinetic_z
grains: {count: 700, diameter: 5.0e-3, density: 2500.0, restitution: 0.91}
cell: {radius: 70.0e-3, height: 60d}
walls:
  base: {model: richman, restitution: 0.91, rms_velocity: 0.341}
  lid: {model: adiabatic}
forcing: {model: none}
closure: {model: jenkins_richman, g0: carnahan_starling_torquato}
numerics:
  grid: [120]
  cycles: 60
  min_cycles: 4
  periodic_tol: 1.0e-4
  initial_temperature: 0.05
