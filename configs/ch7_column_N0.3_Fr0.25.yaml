# Thesis ch. 7 profile case N* = 0.3, Fr = 0.25 (Figs. 7.2-7.3): the scaled steady column
# (Eq. 7.12-7.16). The thesis does not give e for its profile figures; e = 0.85 (a = 5.31, its
# middle fit) here. Printed-defect variants: column.gravity physical|literal,
# column.collisional_conductivity printed|enskog (README, "Bundled scenes").
model: scaled_column
column: {N_star: 0.3, Fr: 0.25, restitution: 0.85, gravity: physical, collisional_conductivity: printed}
