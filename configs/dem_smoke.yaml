# Smoke scene for the DEM: 20 grains of the ch. 5 cell for 2 ms at dt = 1e-6 s. Runs in seconds.
model: dem
grains: {count: 20, diameter: 2.3e-3, mass: 6.47e-6, restitution: 0.66}
cell: {radius: 7.0e-3, height: 20d}
walls:
  base: {model: jenkins_louge, restitution: 0.70}
  side: {model: jenkins_louge, restitution: 0.74}
forcing: {model: sine, frequency: 11110.0, velocity: 0.37}
numerics: {grid: [4, 10], output_phases: 4}
dem: {dt: 1.0e-6, warmup: 1.0e-3, duration: 2.0e-3, sample_interval: 1.0e-5}
