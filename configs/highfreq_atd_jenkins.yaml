# Thesis Fig. 5.21 (ATD-Jenkins side): 80 mustard seeds (d = 2.3 mm, m = 6.47 mg, e = 0.66) in the
# R = 7 mm cell of configs/highfreq_11khz_steady.yaml, lid at 40d, rms base velocity
# V_b* = 1.17 (peak a0ω = √2 · 1.17 · √(g d) = 0.24854 m/s), drive frequency from the command
# line (--set forcing.frequency=F; 55 Hz to 11.11 kHz in the thesis).
#
# Walls: the time-dependent model of ch. 5 is the ch. 4 model ("the time varying hydrodynamic
# model (Chapter 4) ... using appropriate respective boundary conditions", thesis.txt line 880),
# solved in the frame of the shaking cell, where "the base boundary effectively becomes motionless
# and is modelled as a static wall" with the Jenkins–Louge heat flux (Eq. 4.1, lines 637-642).
# §5.6c runs the frequency series "using original theoretical heat flux boundary condition"
# (line 986), i.e. not the heat flux tuned to the MD of §5.6b (line 968): so the base is the
# static Jenkins–Louge dissipative wall (e_b = 0.70, the cell's grain-base restitution), the energy
# enters through the shaking-frame body force a0ω² cos ωt, the side wall Jenkins–Louge
# (e_w = 0.74, Eq. 4.2, line 648), the lid adiabatic as in the steady scene.
#
# The side wall is free-slip (the thesis gives its heat flux, not its velocity condition): the MD's
# smooth cylinder reverses only the normal velocity. A no-slip side wall in the shaking frame
# shears the bed, which barely moves in the lab, at the drive's velocity, and that viscous heating
# grows with the frequency: on 7×40 with slip false the mean T* (z* ≤ 7.4) is 1.28 at 55 Hz and
# 1.98 at 110 Hz, with slip true 0.32 and 0.31, near the 1-D column without side wall (kinetic_z,
# 0.34–0.36 at 55 and 110 Hz on 40–320 cells): tools/results/fig5_21.md.
model: kinetic_rz
grains: {count: 80, diameter: 2.3e-3, mass: 6.47e-6, restitution: 0.66}
cell: {radius: 7.0e-3, height: 40d}
walls:
  base: {model: jenkins_louge, restitution: 0.70}
  side: {model: jenkins_louge, restitution: 0.74, slip: true}
  lid: {model: adiabatic}
forcing: {model: sine, frequency: 55.0, velocity: 0.24854}
closure: {model: jenkins_richman, g0: carnahan_starling_torquato}
numerics:
  # 7×40 (Δr* = 0.43, Δz* = 1), as the steady scene: fast, but coarse. With the no-slip side
  # wall of before (walls.side.slip=false), at 55 Hz (periodic after
  # ≥ 77 cycles, --set numerics.min_cycles=77 --set numerics.cycles=154 --set numerics.grid=[..])
  # against 21×120: base T* 0.579 against 0.693 (−16 %), T*(z*) within 12 % for z* ≤ 7.4 (mean
  # +0.5 %); 7×80 6.6 %, 14×80 2.3 %; 21, 33, 64, 185 s. At 440 Hz (min_cycles 616) 14×80 gives base
  # T* 2.41 where 7×40 gives 1.44 (419 s against 139 s): the grid error grows with the frequency.
  # Not measured, an estimate of why: the drive enters through a compression layer at the base
  # about c/ω thick (c = √(5T/3) ≈ 0.19 m/s at T* = 1: 0.07 mm at 440 Hz, 0.003 mm at 11 kHz,
  # against Δz = 2.3 mm). tools/results/fig5_21.md.
  grid: [7, 40]
  cycles: 200
  min_cycles: 4
  periodic_tol: 1.0e-4
  output_phases: 6
  initial_temperature: 0.05
  petsc: {ts_rtol: 1.0e-3}
