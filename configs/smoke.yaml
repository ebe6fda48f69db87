# Smoke scene: the 38.2 Hz NMR cell (thesis ch. 4) on a coarse grid for two cycles. Runs in seconds.
model: kinetic_rz
grains: {count: 110, diameter: 2.04e-3, mass: 5.66e-6, restitution: 0.68}
cell: {radius: 4.5e-3, height: 8d}
walls:
  base: {model: jenkins_louge, restitution: 0.58}
  side: {model: jenkins_louge, restitution: 0.60}
  lid: {model: adiabatic}
forcing: {model: sine, frequency: 38.2, amplitude: 1.0e-3}
closure: {model: jenkins_richman}
numerics: {grid: [4, 16], cycles: 2, min_cycles: 2, output_phases: 6}
