# Thesis ch. 7 scaling study: the base scene of tools/ch7_scaling.py, which sweeps
# column.N_star over 0.3-10, column.Fr over 0.25-361 and column.restitution over 0.70, 0.85, 0.98
# (a = 4.14, 5.31, 5.97, the thesis's C_phi fits) around it. Change the variants here
# (gravity physical|literal, collisional_conductivity printed|enskog) for the whole study.
# On its own it is the column N* = 1, Fr = 4.
model: scaled_column
column:
  N_star: 1.0
  Fr: 4.0
  restitution: 0.85
  gravity: physical
  collisional_conductivity: printed
