# Thesis §3.6: the steady PEPT bed rolls (up at the axis, down at the wall) only with an inelastic
# side wall.   granpetsc sweep configs/sweeps/pept_side_wall.yaml -o out/pept_side
scene: ../pept_steady.yaml
parameters:
  walls.side.restitution: [0.68, 0.8, 0.9, 1.0]
