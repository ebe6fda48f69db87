# Thesis ch. 6, §6.2 a and §6.4 a: 20 mustard seeds in the R = 7 mm cell of ch. 5, base vibrated at
# 11.1 kHz with a 20 Hz square-wave amplitude modulation, 40 % of each 20 Hz cycle at the high level
# (peak base velocity a_hi*omega = 0.23 m/s) and the rest at half of it ("DC40", Fig. 6.1, 6.3).
# The kinetic-energy series (sampled every 1e-5 s over 2 s, as for Fig. 6.12) gives the spectrum
# and the phase lag at the drive's lines (summary.json kinetic_energy.drive; thesis Table 6.1:
# 2.55 rad at 20 Hz).  Phases are resolved over the 20 Hz cycle.  Set forcing.duty: 0.2 for DC20.
#
# Each switch of level is a one-carrier-period raised-sine ramp (forcing.rise_time) so that z_b
# stays smooth.  The thesis settles the bed at the low level before modulating; here the warm-up
# runs with the modulation on (5 cycles), which reaches the same periodic state.
#
# Velocity distributions (thesis Figs. 6.4-6.5, granpetsc plot --what velocity_distributions):
# v_r, v_theta, v_z over the NMR's 40 mm field of view (thesis.txt line 797) at the three triggers
# of Fig. 6.3, "TR1 near the tripping edge, TR2 after the edge and TR3 at 8.0 ms after TR2"
# (line 1038). The edge (high to low) is at duty/f_m = 20 ms into the cycle; the text gives no
# more than that, so TR1 and TR2 are our reading: windows one NMR echo time (TE = 2.46 ms, line
# 797) long, TR1 ending at the edge, TR2 starting 0.1 ms (past the ramp) after it, TR3 8.0 ms
# after TR2. For DC20 (forcing.duty: 0.2) move all three windows 10 ms earlier.
model: dem
grains: {count: 20, diameter: 2.3e-3, mass: 6.47e-6, restitution: 0.66}
cell: {radius: 7.0e-3, height: 40d}
walls:
  base: {model: jenkins_louge, restitution: 0.70}
  side: {model: jenkins_louge, restitution: 0.74}
  lid: {model: adiabatic}
forcing: {model: square_am, frequency: 11100.0, modulation_frequency: 20.0, duty: 0.4, ratio: 0.5,
          velocity: 0.23}
numerics: {grid: [7, 40], output_phases: 8}
dem:
  grain_grain: {k: 5.60e6, gamma: 25.0}     # Table 5-2, SI (N m^-3/2, N s m^-3/2)
  grain_wall: {k: 1.45e7, gamma: 48.0}
  grain_base: {k: 1.47e7, gamma: 58.0}
  grain_lid: {k: 1.45e7, gamma: 48.0}       # not in the thesis: taken equal to the side wall
  tension: true
  dt: 1.0e-7                                # thesis time step
  lid: true
  warmup: 0.25                              # s: five modulation cycles
  duration: 2.0                             # s sampled, as the thesis's FFT (Fig. 6.12)
  sample_interval: 1.0e-5
  seed: 1
  initial_speed: 0.2
  velocity_distributions:
    regions: {fov: {r: [0, 7mm], z: [0, 40mm]}}
    phases: {TR1: [0.01754, 0.02], TR2: [0.0201, 0.02256], TR3: [0.0281, 0.03056]}   # s into the cycle
    range: 0.85                             # the NMR's velocity window -0.85..0.85 m/s at
    bins: 243                               # 0.007 m/s resolution (thesis.txt line 797)
    frame: lab                              # the NMR measures lab-frame velocities
