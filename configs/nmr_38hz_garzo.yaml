# Thesis ch. 4 (ATD-Garzo): the 38.2 Hz NMR cell of nmr_38hz.yaml (ATD-Jenkins) with the Garzó–Dufty
# closure (closures.md §5, thesis Eq. 3.10–3.30: shear and bulk viscosity, conductivity with the
# corrected kinetic part, Dufour-like flux −μ_φ∇φ, cooling ζ0 with the 1 + 3c*/32 factor and the
# first-order ζ_U∇·u) instead of Jenkins–Richman; g0 of Eq. 3.5. Everything else is identical (the
# thesis's model domain R* = 4.4117, i.e. R = 9.0 mm, and the drive a0 = 0.816 mm calibrated on the
# ATD-Jenkins run), so the two scenes compare the closures (thesis Fig. 4.9, 4.10: Garzó–Dufty
# shows the higher temperature upturn away from the base). The thesis's ATD-Garzo mean sound speed
# is 1.21 (§4.2b, line 671 of /work/shared/reference/thesis.txt); measured here (mpiexec -n 2
# granpetsc run configs/nmr_38hz_garzo.yaml: 14–32 s for the whole process with the load of this
# 2-core machine, periodic after 12 cycles): 1.50 over the column below the lid, 1.05 over the
# continuum region (ends at z* = 3.5–4.7 over the cycle), the dilute top being much hotter than
# with Jenkins–Richman. Table of both cells × both closures: tools/results/ch4_table.md
# (tools/ch4_table.py). See nmr_38hz.yaml for the cell, the walls and the calibration.
model: kinetic_rz
grains: {count: 110, diameter: 2.04e-3, mass: 5.66e-6, restitution: 0.68}
cell: {radius: 9.0e-3, height: 8d}
walls:
  base: {model: jenkins_louge, restitution: 0.58}
  side: {model: jenkins_louge, restitution: 0.60}
  lid: {model: adiabatic}
forcing: {model: sine, frequency: 38.2, amplitude: 0.816e-3}
closure: {model: garzo_dufty, g0: carnahan_starling_torquato}
numerics:
  grid: [16, 32]
  cycles: 40
  min_cycles: 4
  periodic_tol: 1.0e-3
  output_phases: 12
  # 16×32 (Δr* = 0.28, Δz* = 0.25), ts_rtol 1e-3 (ATD-Jenkins): c* (column) 1.170, 0.5 % above a
  # 64×128 run (1.164; cycle-averaged T*(z*) within 1.2 %); 8×32 is 2.5 % above (T*(z*) 5 %),
  # 32×64 0.04 %. Measured at a0 = 0.816 mm: granpetsc run configs/nmr_38hz_thesis_radius.yaml
  # --set forcing.amplitude=0.816e-3 --set numerics.grid=[NR,NZ] (ts_rtol 1e-4 there; at 16×32
  # c* is 1.1708 with 1e-4 and 1.1703 with 1e-3).
  petsc: {ts_rtol: 1.0e-3}
output: {path: result.h5, every_phase: true, profiles_at_r_star: [0.72]}
