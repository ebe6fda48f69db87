# Thesis ch. 7 profile case N* = 1, Fr = 4 (Figs. 7.4-7.5): the scaled steady column
# (Eq. 7.12-7.16). The thesis does not give e for its profile figures; e = 0.85 (a = 5.31, its
# middle fit) here. Printed-defect variants: column.gravity physical|literal,
# column.collisional_conductivity printed|enskog (README, "Bundled scenes").
model: scaled_column
column: {N_star: 1, Fr: 4, restitution: 0.85, gravity: physical, collisional_conductivity: printed}
