# Thesis ch. 4 (ATD-Jenkins): 110 mustard seeds vibrated at 38.2 Hz in the NMR cell
# (Huntley, Martin et al. 2007). Solved in the frame of the shaking cell: static Jenkins–Louge
# dissipative base and side wall (thesis Eq. 4.1, 4.2), adiabatic no-slip lid at 8d.
#
# Drive amplitude: the thesis does not give it. We use a0 = 1.5 mm (Γ = a0 ω²/g = 8.8, peak base
# velocity 0.36 m/s), chosen so that the mean dilute sound speed c* = √(5T*/3) of the cycle- and
# radially averaged temperature lands near the thesis's check (1.17 ATD-Jenkins, 1.1 measured);
# `granpetsc run` reports it as sound_speed_star_mean in summary.json.
#
# Inner diameter 9 mm (R = 4.5 mm; the thesis also quotes R* = 4.4117, i.e. R = 9.0 mm / 2.04 mm / 1.0).
model: kinetic_rz
grains: {count: 110, diameter: 2.04e-3, mass: 5.66e-6, restitution: 0.68}
cell: {radius: 4.5e-3, height: 8d}
walls:
  base: {model: jenkins_louge, restitution: 0.58}
  side: {model: jenkins_louge, restitution: 0.60}
  lid: {model: adiabatic}
forcing: {model: sine, frequency: 38.2, amplitude: 1.5e-3}
closure: {model: jenkins_richman, g0: carnahan_starling_torquato}
numerics:
  grid: [8, 32]
  cycles: 30
  min_cycles: 4
  periodic_tol: 1.0e-3
  output_phases: 12
output: {path: result.h5, every_phase: true}
