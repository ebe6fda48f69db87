# A 16-point sweep of the smoke scene as it is (two cycles a point, default plots): the
# sweep-overhead benchmark of the README.
#   granpetsc sweep configs/sweeps/smoke_4x4.yaml -o out/sweep16 --jobs 2
scene: ../smoke.yaml
parameters:
  grains.restitution: {linspace: [0.6, 0.9, 4]}
  forcing.amplitude: {linspace: [1.0e-3, 2.5e-3, 4]}
