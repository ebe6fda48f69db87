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
model: kinetic_rz
grains: {count: 80, diameter: 2.3e-3, mass: 6.47e-6, restitution: 0.66}
cell: {radius: 7.0e-3, height: 40d}
walls:
  base: {model: jenkins_louge, restitution: 0.70}
  side: {model: jenkins_louge, restitution: 0.74}
  lid: {model: adiabatic}
forcing: {model: sine, frequency: 55.0, velocity: 0.24854}
closure: {model: jenkins_richman, g0: carnahan_starling_torquato}
numerics:
  grid: [7, 40]
  cycles: 200
  min_cycles: 4
  periodic_tol: 1.0e-4
  output_phases: 6
  initial_temperature: 0.05
  petsc: {ts_rtol: 1.0e-3}
