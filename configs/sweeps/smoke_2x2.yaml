# The 2x2 smoke sweep of issue 10 (restitution x drive amplitude on the smoke scene): seconds a point.
#   granpetsc sweep configs/sweeps/smoke_2x2.yaml -o out/sweep_smoke --jobs 2
scene: ../smoke.yaml
parameters:
  grains.restitution: [0.6, 0.8]
  forcing.amplitude: [1.0e-3, 2.0e-3]
