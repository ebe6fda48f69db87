# The continuum model of thesis ch. 6 on the DC20 drive of configs/dem_am_square_dc40.yaml (forcing.duty: 0.2) (20 mustard
# seeds, R = 7 mm, 11.1 kHz carrier, 20 Hz square modulation, 20 % of the cycle at the high level
# a_hi*omega = 0.23 m/s, the rest at half of it: "DC20", §6.2 a, Fig. 6.1): the carrier is
# averaged out (square_am_averaged: a static frame, the base a Richman wall, Eq. 3.34, whose rms
# velocity follows the envelope, V(t) = a_hi √((ω_c² A² + A'²)/2), times F(11.1 kHz) from the
# mustard-seed table), so the time step is bounded by the 20 Hz modulation alone.
# The DEM on the same drive: configs/dem_am_square_dc40.yaml with --set forcing.duty=0.2.
# MEASURED (tools/am_response_compare.py --out out/am_dc20 --scene configs/am_dc20_averaged.yaml
# --dem-set forcing.duty=0.2): continuum (F = 0.417, table of 2026-12-20) lag behind V² 0.89 rad
# (7.1 ms; 1.52 rad from the onset), KE line 0.171 of the mean, τ = 10.2 ms (R² 0.995); DEM (seed 1) 1.13 rad (1.76 from the onset),
# line 0.122, τ = 16.8 ms (R² 0.14). The thesis gives no Table 6.1 for DC20.
model: kinetic_rz
grains: {count: 20, diameter: 2.3e-3, mass: 6.47e-6, restitution: 0.66}
cell: {radius: 7.0e-3, height: 40d}
walls:
  base: {model: richman, restitution: 0.70}
  side: {model: jenkins_louge, restitution: 0.74}
  lid: {model: adiabatic}
forcing: {model: square_am_averaged, frequency: 11100.0, modulation_frequency: 20.0, duty: 0.2,
          ratio: 0.5, velocity: 0.23, flux_table: mustard_seeds}
closure: {model: jenkins_richman, g0: carnahan_starling_torquato}
numerics:
  grid: [2, 40]
  cycles: 45                    # 2.25 s: the DEM scene's 0.25 s warm-up and 2 s record
  min_cycles: 45
  output_phases: 8
  initial_temperature: 0.01     # m²/s²
