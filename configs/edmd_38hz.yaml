# The thesis's ch. 4 cell (§4.2–4.4, Figs. 4.9–4.10) for event-driven hard-sphere MD: 110 mustard
# seeds, R = 9.0 mm (R* = 4.4117), lid at 8d, 38.2 Hz sine with a0 = 0.9 mm as nmr_38hz_thesis_radius
# (its continuum partner). Restitutions 0.68 / 0.60 / 0.58 (pair / side / base), elastic lid.
# 10^6 collisions of warm-up (thesis §4.2), then 2·10^6 sampled on the continuum grid, 12 phases.
# Inelastic collapse: TC model with t_c = 1 µs and elastic impacts below v_min = 1 cm/s (grains
# gliding along the side wall); tools/edmd_38hz.py --sensitivity measures their effect (t_c = 1 µs,
# v_min = 0: 86 % of the collisions are wall chatter; mean c* moves by < 1 % between v_min = 1 and
# 10 mm/s; t_c = 40 µs raises it by 3-4 %).
model: edmd
grains: {count: 110, diameter: 2.04e-3, mass: 5.66e-6, restitution: 0.68}
cell: {radius: 9.0e-3, height: 8d}
walls:
  base: {model: jenkins_louge, restitution: 0.58}
  side: {model: jenkins_louge, restitution: 0.60}
  lid: {model: adiabatic}
forcing: {model: sine, frequency: 38.2, amplitude: 0.9e-3}
numerics: {grid: [8, 32], output_phases: 12}
output: {path: result.h5, every_phase: true}
edmd: {warmup_collisions: 1000000, collisions: 2000000, seed: 1, tc: 1.0e-6, v_min: 0.01,
       sample_interval: 2.18e-4, initial_speed: 0.2}
