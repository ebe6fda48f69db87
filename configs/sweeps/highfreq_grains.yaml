# Thesis ch. 5, Table 5-1: the 11.1 kHz steady continuum cell with 10 to 80 grains (effective base
# flux, Richman base).   granpetsc sweep configs/sweeps/highfreq_grains.yaml -o out/highfreq
scene: ../highfreq_11khz_steady.yaml
parameters:
  grains.count: [10, 20, 40, 60, 80]
