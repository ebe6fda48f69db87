# The continuum model of thesis ch. 6 on configs/dem_am_square_dc40.yaml's drive (20 mustard
# seeds, R = 7 mm, 11.1 kHz carrier, 20 Hz square modulation, 40 % of the cycle at the high level
# a_hi*omega = 0.23 m/s, the rest at half of it: "DC40", §6.2 a, Fig. 6.1): the carrier is
# averaged out (square_am_averaged: a static frame, the base a Richman wall, Eq. 3.34, whose rms
# velocity follows the envelope, V(t) = a_hi √((ω_c² A² + A'²)/2), times F(11.1 kHz) from the
# mustard-seed table), so the time step is bounded by the 20 Hz modulation alone.
# MEASURED (tools/am_response_compare.py --out out/am_dc40 [--seed S]; analysis after the DEM's
# 0.25 s warm-up, 2 s record; the continuum with F(11.1 kHz) = 0.417 of the table of 2026-12-20):
# the continuum runs 2.25 s in 4.3 s wall (a shared 2-core machine), its kinetic energy's 20 Hz
# line is 0.220 of its mean and lags the drive's V² line by 0.96 rad (7.7 ms; 2.22 rad from the
# switch to the high level, Table 6.1's convention); the first-order lag model (thesis §6.4,
# Eq. 6.1-6.2) fits it with τ = 11.5 ms (R² 0.997). The
# DEM on the same drive (configs/dem_am_square_dc40.yaml, seeds 1-3): lag 1.15, 0.99, 1.05 rad
# (2.40, 2.24, 2.30 from the onset), line 0.12 of the mean, τ = 17.5, 12.0, 13.6 ms (R² 0.15-0.20:
# the 20-grain KE is noisy). The thesis: 2.55 rad at 20.1 Hz (Table 6-1, lines 1117, 1131-1136),
# a 0.0219 s lag time, 1/b = 0.015 s (line 1115). Settling both at the low level for 5 cycles
# first (--onset-cycles 5): continuum 0.98 rad, DEM (seed 1) 1.09 rad. The phases at 10.3 and
# 40.05 Hz (Table 6.1: −1.715, 1.627 rad; from the record's start): DEM (seeds 1-3) 3.10, 2.56,
# 3.04 (0.43 with the onset) and −2.05, −1.88, −2.36; continuum 0.74 (−0.32 with the onset) and
# −1.98. Neither model has a 10.3 Hz line (the continuum is periodic at 20 Hz: its phase there is
# leakage); the 40.05 Hz one, next to the modulation's 2nd harmonic, agrees between the models
# but not with the thesis.
# The grid warns that 90 % of the grains sit in the lowest 2 cells (a cold, dense base layer).
# forcing.duty: 0.2 is DC20 (configs/am_dc20_averaged.yaml).
model: kinetic_rz
grains: {count: 20, diameter: 2.3e-3, mass: 6.47e-6, restitution: 0.66}
cell: {radius: 7.0e-3, height: 40d}
walls:
  base: {model: richman, restitution: 0.70}
  side: {model: jenkins_louge, restitution: 0.74}
  lid: {model: adiabatic}
forcing: {model: square_am_averaged, frequency: 11100.0, modulation_frequency: 20.0, duty: 0.4,
          ratio: 0.5, velocity: 0.23, flux_table: mustard_seeds}
closure: {model: jenkins_richman, g0: carnahan_starling_torquato}
numerics:
  grid: [2, 40]
  cycles: 45                    # 2.25 s: the DEM scene's 0.25 s warm-up and 2 s record
  min_cycles: 45
  output_phases: 8
  initial_temperature: 0.01     # m²/s²
