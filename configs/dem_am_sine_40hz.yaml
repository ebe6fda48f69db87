# Thesis ch. 6, §6.2 b and §6.4 b: 60 mustard seeds (more than one layer at rest) in the R = 7 mm
# cell of ch. 5, base vibrated at 11.1 kHz with a 40 Hz sinusoidal amplitude modulation, maximum
# peak base velocity 0.37 m/s (Fig. 6.2, 6.14-6.17).  The low level is not given in the thesis:
# forcing.ratio = 0.5 is our choice (document yours).  Phases are resolved over the 40 Hz cycle
# (8 phases, as Fig. 6.17 c); the KE spectrum shows the 40 Hz line (Fig. 6.16) and summary.json
# kinetic_energy.drive its lag behind the envelope.  Thesis Fig. 6.18 raises the drive 1.45 times
# to match the 40 Hz flux: --set forcing.velocity=0.5365.
# Velocity distributions: the thesis shows none for this drive; we sample the NMR's 40 mm field of
# view (thesis.txt line 797) and the ch. 5 heights (Fig. 5.5), resolved over the 8 output phases.
model: dem
grains: {count: 60, diameter: 2.3e-3, mass: 6.47e-6, restitution: 0.66}
cell: {radius: 7.0e-3, height: 40d}
walls:
  base: {model: jenkins_louge, restitution: 0.70}
  side: {model: jenkins_louge, restitution: 0.74}
  lid: {model: adiabatic}
forcing: {model: sine_am, frequency: 11100.0, modulation_frequency: 40.0, ratio: 0.5, velocity: 0.37}
numerics: {grid: [7, 40], output_phases: 8}
dem:
  grain_grain: {k: 5.60e6, gamma: 25.0}     # Table 5-2, SI (N m^-3/2, N s m^-3/2)
  grain_wall: {k: 1.45e7, gamma: 48.0}
  grain_base: {k: 1.47e7, gamma: 58.0}
  grain_lid: {k: 1.45e7, gamma: 48.0}       # not in the thesis: taken equal to the side wall
  tension: true
  dt: 1.0e-7                                # thesis time step
  lid: true
  warmup: 0.25                              # s: ten modulation cycles
  duration: 2.0                             # s sampled, as the thesis's FFT (Fig. 6.16)
  sample_interval: 1.0e-5
  seed: 1
  initial_speed: 0.2
  velocity_distributions:
    regions:
      fov: {r: [0, 7mm], z: [0, 40mm]}
      z4mm: {r: [0, 7mm], z: [2.85mm, 5.15mm]}
      z8mm: {r: [0, 7mm], z: [6.85mm, 9.15mm]}
      z16mm: {r: [0, 7mm], z: [14.85mm, 17.15mm]}
    bins: 120                               # over +-(5 sigma_ref + peak base velocity)
    frame: lab
