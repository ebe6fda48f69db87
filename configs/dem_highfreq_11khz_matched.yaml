# Thesis §5.6 b (line 968): the flux matching of Figs. 5.18-5.20. The soft-sphere DEM of
# configs/dem_highfreq_11khz.yaml (40 mustard seeds, R = 7 mm, 11.11 kHz) with the peak base
# velocity raised 1.33 times (0.37 -> 0.4921 m/s) "to match these heat fluxes" with the hard-sphere
# continuum model at the unraised drive (configs/highfreq_11khz_steady.yaml, Richman base, F = 1).
# MEASURED (granpetsc run configs/dem_highfreq_11khz_matched.yaml -o out/m --set dem.seed=S, 0.3 s
# warm-up, 0.5 s sampled, about 5 s each): base heat flux Q_b = 2.50, 2.23, 2.49 W/m² (seeds 1-3;
# at 0.37 m/s 1.97, the DEM sweep), base T* 1.32, 1.10, 1.49, DEM/Richman 0.375, 0.325, 0.379 (θ the
# average over the 24 phases, 2026-12-20; over the whole cycle it read 3.12, 2.89, 3.29). The
# hard-sphere continuum cell at the unraised drive gives 3.96 W/m² (configs/highfreq_11khz_steady.yaml):
# matching it takes about twice the velocity here (--set forcing.velocity=0.74: 3.72, 4.02 W/m²,
# seeds 1-2; 0.629 m/s, ×1.7: 3.29, 3.24). The thesis matches the hard-sphere MD's flux, not
# the continuum's: its 1.33 is not a match to this continuum's Richman base.
model: dem
grains: {count: 40, diameter: 2.3e-3, mass: 6.47e-6, restitution: 0.66}
cell: {radius: 7.0e-3, height: 40d}
walls:
  base: {model: jenkins_louge, restitution: 0.70}
  side: {model: jenkins_louge, restitution: 0.74}
  lid: {model: adiabatic}
forcing: {model: sine, frequency: 11110.0, velocity: 0.4921}
numerics: {grid: [7, 40], output_phases: 24}   # 24: the cycle-averaged θ is the phase average
dem:
  grain_grain: {k: 5.60e6, gamma: 25.0}     # Table 5-2, SI (N m^-3/2, N s m^-3/2)
  grain_wall: {k: 1.45e7, gamma: 48.0}
  grain_base: {k: 1.47e7, gamma: 58.0}
  grain_lid: {k: 1.45e7, gamma: 48.0}       # not in the thesis: taken equal to the side wall
  tension: true
  dt: 1.0e-7                                # thesis time step
  lid: true
  warmup: 0.3                               # s before sampling
  duration: 0.5                             # s sampled
  sample_interval: 1.0e-5
  seed: 1
  initial_speed: 0.3
