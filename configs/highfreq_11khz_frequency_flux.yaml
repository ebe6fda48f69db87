# configs/highfreq_11khz_steady.yaml (thesis ch. 5, Table 5-1 row 4: 40 mustard seeds, R = 7 mm,
# 11.11 kHz, 0.74 m/s peak to peak, lid at 40d) with the base flux the grain-base contact time
# allows (thesis §5.6, Fig. 5.16): the forcing frequency_flux averages the 11.11 kHz carrier out
# (a static frame) and the Richman base (Eq. 3.34, V = 0.37/√2 m/s from the forcing) gives
# F(f) times its flux, F from the mustard-seed table granpetsc ships (the DEM/Richman ratio of
# tools/dem_frequency_sweep.py, granpetsc_forcing/data/flux_factor_mustard_seeds.csv).
# MEASURED (granpetsc run configs/highfreq_11khz_frequency_flux.yaml -o out/ff, 2026-12-20): steady
# in 10 pseudo-steps, F(11.11 kHz) = 0.417, base T* = 0.711, base heat flux 2.11 W/m²; the same cell
# with F = 1 (configs/highfreq_11khz_steady.yaml): T* = 2.083, 3.96 W/m²; the DEM at 11.11 kHz
# (tools/dem_frequency_sweep.py, seeds 1-3, the table's run, base θ0 averaged over 24 phases):
# Q_b = 1.97 W/m² (1.92-2.01), base T* = 1.06 (0.99-1.11). F brings the flux to the DEM's (2.11
# against 1.97 W/m²) but cools the base below the DEM's: F is the DEM/Richman ratio at the DEM's
# own base temperature, and Richman's flux at the colder continuum base is larger. The grid warns
# that 90 % of the grains sit in the lowest 3 cells (a dense, cold base layer).
model: kinetic_rz
grains: {count: 40, diameter: 2.3e-3, mass: 6.47e-6, restitution: 0.66}
cell: {radius: 7.0e-3, height: 40d}
walls:
  base: {model: richman, restitution: 0.70}
  side: {model: jenkins_louge, restitution: 0.74}
  lid: {model: adiabatic}
forcing: {model: frequency_flux, frequency: 11110.0, velocity: 0.37, flux_table: mustard_seeds}
closure: {model: jenkins_richman, g0: carnahan_starling_torquato}
numerics:
  grid: [7, 40]
  cycles: 40
  min_cycles: 4
  periodic_tol: 1.0e-4
  initial_temperature: 0.05     # m²/s² (T* ≈ 2.2): a hot start, close to the steady state
