# Thesis ch. 5, Table 5-1 row 4: 40 mustard seeds (d = 2.3 mm, m = 6.47 mg) in the R = 7 mm cell,
# base vibrated at 11.11 kHz with 0.74 m/s peak-to-peak base velocity (peak a0*omega = 0.37 m/s,
# a0 = 5.3 um), simulated particle by particle with the soft-sphere DEM (thesis §5.3 b).
#
# In the DEM the restitution is not an input: it follows from the Kuwabara-Kono law (Eq. 5.1) with
# the Table 5-2 coefficients under `dem:` and depends on the impact speed (grain-base e = 0.78,
# 0.69, 0.68 at 0.1, 0.74, 1.0 m/s; `granpetsc dem-restitution` prints it). The restitutions under
# grains/walls are the measured means (0.66 / 0.74 / 0.70, §5.2 c) for the continuum model (run the
# same file with --set model=kinetic_rz) and for the Richman base flux the DEM reports beside its own.
model: dem
grains: {count: 40, diameter: 2.3e-3, mass: 6.47e-6, restitution: 0.66}
cell: {radius: 7.0e-3, height: 40d}
walls:
  base: {model: jenkins_louge, restitution: 0.70}
  side: {model: jenkins_louge, restitution: 0.74}
  lid: {model: adiabatic}
forcing: {model: sine, frequency: 11110.0, velocity: 0.37}
numerics: {grid: [7, 40], output_phases: 24}   # 24: the cycle-averaged θ is the phase average
dem:
  grain_grain: {k: 5.60e6, gamma: 25.0}     # Table 5-2, SI (N m^-3/2, N s m^-3/2)
  grain_wall: {k: 1.45e7, gamma: 48.0}
  grain_base: {k: 1.47e7, gamma: 58.0}
  grain_lid: {k: 1.45e7, gamma: 48.0}       # not in the thesis: taken equal to the side wall
  tension: true                             # Eq. 5.1 as written (attractive tail); false clips it
  dt: 1.0e-7                                # thesis time step
  lid: true                                 # lid at cell.height, moving with the cell
  warmup: 0.2                               # s before sampling
  duration: 1.0                             # s sampled (fields, base heat flux, KE series)
  sample_interval: 1.0e-5                   # s, as the thesis's KE series (Fig. 6.12)
  seed: 1
  initial_speed: 0.3
  velocity_distributions:                   # thesis Fig. 5.5 (Table 5-1 case 4, this scene): v_z at
    regions:                                # z = 4, 8, 16 mm (thesis.txt line 839). Our slices are one d
      z4mm: {r: [0, 7mm], z: [2.85mm, 5.15mm]}      # thick about each height (our choice: the NMR
      z8mm: {r: [0, 7mm], z: [6.85mm, 9.15mm]}      # pixel is 0.312 mm, 7x fewer samples), over the
      z16mm: {r: [0, 7mm], z: [14.85mm, 17.15mm]}   # whole radius: the NMR integrates through
    range: 0.85                             # the cell (line 797); the NMR's velocity window
    bins: 243                               # -0.85..0.85 m/s at 0.007 m/s resolution (line 797)
    frame: lab                              # the NMR measures lab-frame velocities
