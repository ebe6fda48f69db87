# Thesis ch. 4 (ATD-Jenkins): 110 mustard seeds (d = 2.04 mm, m = 5.66 mg, e = 0.68) vibrated at
# 38.2 Hz in the NMR cell (Huntley, Martin et al. 2007). Solved in the frame of the shaking cell:
# static Jenkins–Louge dissipative base (e_b = 0.58, glass) and side wall (e_w = 0.60, acetal),
# thesis Eq. 4.1/4.2, adiabatic no-slip lid at 8d, Jenkins–Richman closure with g0 of Eq. 3.5.
#
# Cell: the thesis's model domain, R* = R/d = 4.4117 (thesis §4.2, line 631 of
# /work/shared/reference/thesis.txt), i.e. R = 9.0 mm: the experimental cell's inner *diameter*
# (9 mm, §4.3b, line 689) taken as the radius. 110 grains are then ~1.6 close-packed monolayers.
# The experimental R = 4.5 mm cell is nmr_38hz_experimental_cell.yaml.
#
# Drive amplitude: the thesis does not give it; a0 is calibrated so that the mean dilute sound
# speed c* = √(5T*/3) "based on the radially time averaged granular temperature" (§4.2b, line 671)
# is the thesis's ATD-Jenkins 1.17, averaged over the whole column below the lid (summary.json
# sound_speed_star_mean_column; the thesis's domain is that column, its lid at the continuum limit):
#   granpetsc sweep configs/sweeps/nmr_38hz_calibration.yaml -o out/nmr_calibration --jobs 2
#   granpetsc sweep collect out/nmr_calibration
#   .venv/bin/python tools/calibrate_amplitude.py out/nmr_calibration/table.csv --target 1.17
# gives a0 = 0.816 mm (Γ = a0ω²/g = 4.8). Measured at that a0 (mpiexec -n 2 granpetsc run
# configs/nmr_38hz.yaml, 2026-12-19, quiet 2-core machine: 5.7–6.0 s for the whole process with
# the default PNGs, 3.1–3.3 s of solve; periodic after 8 cycles): c* = 1.173 over the column,
# 0.998 over the continuum region, which ends at z* = 3.4–4.4 over the cycle (thesis 6.2d–8d,
# line 646); axis/wall T* 0.71 at φ = π (thesis ≈ 1.4, line 693). Calibrated on the continuum-region mean instead, a0 would be
# 0.917 mm. Both cells × both closures against the thesis: tools/results/ch4_table.md
# (tools/ch4_table.py).
model: kinetic_rz
grains: {count: 110, diameter: 2.04e-3, mass: 5.66e-6, restitution: 0.68}
cell: {radius: 9.0e-3, height: 8d}
walls:
  base: {model: jenkins_louge, restitution: 0.58}
  side: {model: jenkins_louge, restitution: 0.60}
  lid: {model: adiabatic}
forcing: {model: sine, frequency: 38.2, amplitude: 0.816e-3}
closure: {model: jenkins_richman, g0: carnahan_starling_torquato}
numerics:
  grid: [16, 32]
  cycles: 40
  min_cycles: 4
  periodic_tol: 1.0e-3
  output_phases: 12
  # 16×32 (Δr* = 0.28, Δz* = 0.25), ts_rtol 1e-3: c* (column) 1.170, 0.5 % above a
  # 64×128 run (1.164; cycle-averaged T*(z*) within 1.2 %); 8×32 is 2.5 % above (T*(z*) 5 %),
  # 32×64 0.04 %. Measured at a0 = 0.816 mm: granpetsc run configs/nmr_38hz_thesis_radius.yaml
  # --set forcing.amplitude=0.816e-3 --set numerics.grid=[NR,NZ] (ts_rtol 1e-4 there; at 16×32
  # c* is 1.1708 with 1e-4 and 1.1703 with 1e-3).
  petsc: {ts_rtol: 1.0e-3}
output: {path: result.h5, every_phase: true, profiles_at_r_star: [0.72]}
