# The steady continuum cell of configs/highfreq_11khz_frequency_flux.yaml (40 mustard seeds, R = 7 mm,
# 0.74 m/s peak to peak) over the drive frequency, the base flux F(f) times Richman's (thesis §5.6,
# Fig. 5.16, F from the shipped mustard-seed table): the continuum side of the DEM frequency sweep
# (configs/sweeps/dem_frequency.yaml).
# MEASURED (the commands below, 7 steady points in 8.6 s on 2 jobs, 2026-12-20): base T* and heat
# flux Q_b of the continuum against the DEM's (tools/dem_frequency_sweep.py --seeds 1 2 3
# --duration 0.5, the run that wrote the table; its base θ0 the average over 24 phases): the
# continuum follows the DEM's collapse of the flux (thesis Fig. 5.16) and lies 5-13 % above the
# DEM's; its base is colder than the DEM's at every frequency (the hard-sphere Richman base gives
# 3.96 W/m² at F = 1, the DEM 3.03 at 1 kHz):
#   f (kHz)          1     2     3     5     8     11.11  15
#   F (table)        0.80  0.84  0.77  0.72  0.57  0.42   0.19
#   continuum T*     1.63  1.71  1.55  1.43  1.06  0.71   0.23
#   continuum Q_b    3.43  3.53  3.33  3.18  2.67  2.11   1.06   W/m²
#   DEM T*           2.36  2.46  2.18  2.08  1.45  1.06   0.43
#   DEM Q_b          3.03  3.12  2.99  2.85  2.49  1.97   1.02   W/m²
# At 20 kHz (F = 0.002) the base gives the bed no energy and there is no fluidised steady state.
#   granpetsc sweep configs/sweeps/frequency_flux.yaml -o out/frequency_flux
#   granpetsc sweep collect out/frequency_flux
#   granpetsc plot out/frequency_flux --y base.heat_flux
scene: ../highfreq_11khz_frequency_flux.yaml
parameters:
  forcing.frequency: [1000.0, 2000.0, 3000.0, 5000.0, 8000.0, 11110.0, 15000.0]
