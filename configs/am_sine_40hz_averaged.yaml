# The continuum model of thesis ch. 6 on configs/dem_am_sine_40hz.yaml's drive (§6.2 b, §6.4 b:
# 60 mustard seeds, R = 7 mm, 11.1 kHz carrier under a 40 Hz sine envelope, maximum peak base
# velocity 0.37 m/s, low level half of it, ratio 0.5 being our choice as in the DEM scene): the
# carrier is averaged out (sine_am_averaged: a static frame, the base a Richman wall, Eq. 3.34,
# with V(t) = a_hi √((ω_c² A² + A'²)/2) following the envelope, times F(11.1 kHz) from the
# mustard-seed table), so the time step is bounded by the 40 Hz modulation alone.
# MEASURED (tools/am_response_compare.py --out out/am_sine --scene configs/am_sine_40hz_averaged.yaml
# --dem-scene configs/dem_am_sine_40hz.yaml): continuum (F = 0.417, table of 2026-12-20) KE line
# at 40 Hz 0.252 of the mean, lag behind V² 0.99 rad (3.9 ms), τ = 6.1 ms (R² 0.999); DEM (seed 1) 0.065 of the mean, 1.10 rad
# (4.4 ms), τ = 7.9 ms (R² 0.08). The thesis gives no phase for the sine AM (§6.4 b, Fig. 6.14:
# "a slight lag similar to one observed in square wave modulation"); the first-order model with
# its 1/b = 0.015 s (line 1115) lags 1.31 rad at 40 Hz.
model: kinetic_rz
grains: {count: 60, diameter: 2.3e-3, mass: 6.47e-6, restitution: 0.66}
cell: {radius: 7.0e-3, height: 40d}
walls:
  base: {model: richman, restitution: 0.70}
  side: {model: jenkins_louge, restitution: 0.74}
  lid: {model: adiabatic}
forcing: {model: sine_am_averaged, frequency: 11100.0, modulation_frequency: 40.0, ratio: 0.5,
          velocity: 0.37, flux_table: mustard_seeds}
closure: {model: jenkins_richman, g0: carnahan_starling_torquato}
numerics:
  grid: [2, 40]
  cycles: 90                    # 2.25 s: the DEM scene's 0.25 s warm-up and 2 s record
  min_cycles: 90
  output_phases: 8
  initial_temperature: 0.01     # m²/s²
