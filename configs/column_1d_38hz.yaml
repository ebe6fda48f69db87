# The 38.2 Hz experimental NMR cell (thesis ch. 4, configs/nmr_38hz_experimental_cell.yaml, here at
# its earlier drive a0 = 1.5 mm) as a 1-D column (model kinetic_z):
# 110 mustard seeds over the cross-section of the R = 4.5 mm cell, lid at 8 d, a Jenkins–Louge
# base (e_b = 0.58) vibrated at 38.2 Hz, 1.5 mm amplitude, in the frame of the shaking cell (TS
# BDF2). No side wall: the laterally uniform cell without side losses (its side wall would be
# {model: adiabatic, slip: true}); the 2-D scene's side losses (e_w = 0.60) are absent, so the
# column is hotter than the cell.
model: kinetic_z
grains: {count: 110, diameter: 2.04e-3, mass: 5.66e-6, restitution: 0.68}
cell: {radius: 4.5e-3, height: 8d}
walls:
  base: {model: jenkins_louge, restitution: 0.58}
  lid: {model: adiabatic}
forcing: {model: sine, frequency: 38.2, amplitude: 1.5e-3}
closure: {model: jenkins_richman, g0: carnahan_starling_torquato}
numerics:
  grid: [32]
  cycles: 40
  min_cycles: 4
  periodic_tol: 1.0e-4
  output_phases: 12
