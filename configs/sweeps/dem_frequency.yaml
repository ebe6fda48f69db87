# Base heat flux against drive frequency at fixed peak base velocity with the soft-sphere DEM
# (thesis Fig. 5.16; was tools/dem_frequency_sweep.py). The scene's forcing gives the velocity, so
# changing the frequency keeps it. The collect step:
#   granpetsc sweep configs/sweeps/dem_frequency.yaml -o out/dem_frequency
#   granpetsc sweep collect out/dem_frequency
#   granpetsc plot out/dem_frequency --y base.heat_flux_over_richman
# The thesis: Q_b close to Richman's flat-base value up to ~5 kHz, collapsing towards ~20 kHz.
scene: ../dem_highfreq_11khz.yaml
parameters:
  forcing.frequency: [1000.0, 2000.0, 3000.0, 5000.0, 8000.0, 11110.0, 15000.0, 20000.0, 25000.0, 30000.0]
set: {dem.warmup: 0.3, dem.duration: 0.3}
