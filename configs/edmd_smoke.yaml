# Smoke scene for event-driven MD: the ch. 4 cell (edmd_38hz.yaml) for 2·10^4 + 5·10^4 collisions.
# Runs in seconds.
model: edmd
grains: {count: 110, diameter: 2.04e-3, mass: 5.66e-6, restitution: 0.68}
cell: {radius: 9.0e-3, height: 8d}
walls:
  base: {model: jenkins_louge, restitution: 0.58}
  side: {model: jenkins_louge, restitution: 0.60}
  lid: {model: adiabatic}
forcing: {model: sine, frequency: 38.2, amplitude: 0.9e-3}
numerics: {grid: [4, 16], output_phases: 4}
edmd: {warmup_collisions: 20000, collisions: 50000, seed: 1, tc: 1.0e-6, v_min: 0.01,
       sample_interval: 6.5e-4}
