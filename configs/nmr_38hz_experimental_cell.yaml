# Thesis ch. 4 (ATD-Jenkins) in the experimental NMR cell: inner diameter 9 mm, R = 4.5 mm
# (R* = 2.206; thesis §4.3b, line 689 of /work/shared/reference/thesis.txt), the cell the thesis's
# experiments used, against its model domain R* = 4.4117 (R = 9.0 mm) of nmr_38hz.yaml. Grains,
# walls, lid, drive frequency and closure as there: 110 mustard seeds (d = 2.04 mm, m = 5.66 mg,
# e = 0.68) vibrated at 38.2 Hz, solved in the frame of the shaking cell, static Jenkins–Louge
# base (e_b = 0.58) and side wall (e_w = 0.60), Eq. 4.1/4.2, adiabatic no-slip lid at 8d. The bed
# is dense here (mean φ = 0.47 below the lid).
#
# Drive amplitude a0 = 2.70 mm (Γ = a0ω²/g = 15.9), calibrated as nmr_38hz.yaml's: the mean dilute
# sound speed c* = √(5T*/3) of the radially and cycle-averaged temperature over the column below
# the lid is the thesis's ATD-Jenkins 1.17 (§4.2b, line 671):
#   granpetsc sweep configs/sweeps/nmr_38hz_calibration.yaml -o out/nmr_calibration --jobs 2
#   granpetsc sweep collect out/nmr_calibration
#   .venv/bin/python tools/calibrate_amplitude.py out/nmr_calibration/table.csv --target 1.17
# (a0 = 2.697 mm). Measured at a0 = 2.70 mm (mpiexec -n 2 granpetsc run
# configs/nmr_38hz_experimental_cell.yaml: 10–13 s for the whole process with the load of this
# 2-core machine, periodic after 7 cycles): c* = 1.171; the continuum reaches the lid at every
# phase, so both means (column, continuum region) are the same; axis/wall T* 0.89 at φ = π (thesis
# ≈ 1.4, line 693). With --set closure.model=garzo_dufty c* is 1.207 (thesis ATD-Garzo 1.21).
# Table of both cells × both closures: tools/results/ch4_table.md (tools/ch4_table.py).
model: kinetic_rz
grains: {count: 110, diameter: 2.04e-3, mass: 5.66e-6, restitution: 0.68}
cell: {radius: 4.5e-3, height: 8d}
walls:
  base: {model: jenkins_louge, restitution: 0.58}
  side: {model: jenkins_louge, restitution: 0.60}
  lid: {model: adiabatic}
forcing: {model: sine, frequency: 38.2, amplitude: 2.70e-3}
closure: {model: jenkins_richman, g0: carnahan_starling_torquato}
numerics:
  grid: [8, 32]
  cycles: 40
  min_cycles: 4
  periodic_tol: 1.0e-3
  output_phases: 12
  # 8×32 (Δr* = 0.28, Δz* = 0.25), ts_rtol 1e-3: c* 1.171, 0.35 % above a 32×128, ts_rtol 1e-4
  # run (1.1665; cycle-averaged T*(z*) within 0.6 %; 16×64: 1.1672, 0.2 %). Measured at a0 =
  # 2.70 mm: --set numerics.grid=[NR,NZ] --set numerics.petsc.ts_rtol=1e-4
  petsc: {ts_rtol: 1.0e-3}
output: {path: result.h5, every_phase: true, profiles_at_r_star: [0.72]}
