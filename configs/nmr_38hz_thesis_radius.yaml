# The thesis's ch. 4 model cell (ATD-Jenkins) with its own model input R* = R/d = 4.4117, i.e.
# R = 9.0 mm: 110 mustard seeds form ~1.6 close-packed monolayers ("two monolayers", thesis §4.3b),
# mean φ = 0.12 below the lid at 8d. The same cell as nmr_38hz.yaml (which became this cell, with
# the drive calibrated to a0 = 0.816 mm), kept at the earlier drive a0 = 0.9 mm (Γ = 5.3, peak base
# velocity 0.22 m/s) and the default ts_rtol 1e-4: it is the continuum partner of the event-driven
# MD scene edmd_38hz.yaml (same a0; tools/edmd_38hz.py compares the two).
#
# Measured (granpetsc run configs/nmr_38hz_thesis_radius.yaml): mean dilute sound speed c* =
# √(5T*/3) of the cycle- and radially averaged temperature 1.29 over the column below the lid
# (sound_speed_star_mean_column), 1.14 over the continuum region (sound_speed_star_mean), against
# 1.17 (thesis ATD-Jenkins) and 1.1 (NMR); the continuum-limit height of the cycle average is 4.5d
# (thesis: 6.2d–8d over a cycle).
model: kinetic_rz
grains: {count: 110, diameter: 2.04e-3, mass: 5.66e-6, restitution: 0.68}
cell: {radius: 9.0e-3, height: 8d}
walls:
  base: {model: jenkins_louge, restitution: 0.58}
  side: {model: jenkins_louge, restitution: 0.60}
  lid: {model: adiabatic}
forcing: {model: sine, frequency: 38.2, amplitude: 0.9e-3}
closure: {model: jenkins_richman, g0: carnahan_starling_torquato}
numerics:
  grid: [16, 32]
  cycles: 40
  min_cycles: 4
  periodic_tol: 1.0e-3
  output_phases: 12
output: {path: result.h5, every_phase: true}
