# configs/nmr_38hz.yaml as it was at commit afeea4e (R = 4.5 mm, a0 = 1.5 mm, 8×32): the main scene
# that issue 8 measures its speed-up on, kept so that tools/speed_against_baseline.py runs the
# same job on the baseline and on this checkout.
# Thesis ch. 4 (ATD-Jenkins): 110 mustard seeds (d = 2.04 mm, m = 5.66 mg, e = 0.68) vibrated at
# 38.2 Hz in the NMR cell (Huntley, Martin et al. 2007). Solved in the frame of the shaking cell:
# static Jenkins–Louge dissipative base (e_b = 0.58, glass) and side wall (e_w = 0.60, acetal),
# thesis Eq. 4.1/4.2, adiabatic no-slip lid at 8d, Jenkins–Richman closure with g0 of Eq. 3.5.
#
# Cell: inner diameter 9 mm (R = 4.5 mm) as the thesis's experimental section states. Note that the
# thesis's model input R* = R/d = 4.4117 means R = 9.0 mm, which is also what "110 grains = two
# close-packed monolayers" needs (a 9 mm-diameter disc holds ~18 grains per monolayer). In this
# cell the bed is dense (mean φ = 0.47 below the lid), so it runs colder than the thesis's model:
# see nmr_38hz_thesis_radius.yaml for the R* = 4.4117 cell.
#
# Drive amplitude: the thesis does not give it. a0 = 1.5 mm (Γ = a0ω²/g = 8.8, peak base velocity
# 0.36 m/s): the mean dilute sound speed c* = √(5T*/3) of the cycle- and radially averaged
# temperature over the continuum region (sound_speed_star_mean in summary.json) is then 0.83, against
# 1.17 (thesis ATD-Jenkins) and 1.1 (NMR). In this dense cell c* does not grow with the drive
# (0.79 at a0 = 2 mm), so no amplitude reaches the thesis's value here.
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
  cycles: 40
  min_cycles: 4
  periodic_tol: 1.0e-3
  output_phases: 12
  # tools/work_precision.py: 8×32 at ts_rtol 1e-3 is within 0.6 % of a 32×128 reference
  # (cycle-averaged T*(z*)) at ~30 s on 2 ranks, periodic state included
  petsc: {ts_rtol: 1.0e-3}
output: {path: result.h5, every_phase: true}
