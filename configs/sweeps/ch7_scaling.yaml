# Thesis ch. 7, Table 7.1: the 1-D scaled column over (N*, Fr, e); scaling figures T0*, T0/T_inf,
# phi0, phi_max, z*_max in each point's summary.   granpetsc sweep configs/sweeps/ch7_scaling.yaml -o out/ch7
scene: ../ch7_scaling.yaml
parameters:
  column.N_star: [0.3, 1.0, 2.0, 3.0, 3.7, 10.0]
  column.Fr: {logspace: [0.25, 361.0, 7]}
  column.restitution: [0.70, 0.85, 0.98]
