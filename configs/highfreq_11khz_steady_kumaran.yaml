# Thesis ch. 5, Fig. 5.15's comparison in a run: configs/highfreq_11khz_steady.yaml (40 mustard seeds,
# R = 7 mm, 11.11 kHz, 0.74 m/s peak to peak: V_b* = 1.74, e_b = 0.70, lid at 40d) with the
# Kumaran (1998) base, thesis Eq. 5.4: I_e* = 4T0*(1 + e_b)²V_b*² + 2(e_b² − 1)T0*² (the thesis
# prints T0 in the second term; corrected), a small-V expansion that can take energy out of a hot bed.
# As with the Richman base, the drive is not resolved in time and the base pressure is the bed's
# weight, N_g m g/(π R²) (Eq. 3.35; base_pressure: auto = weight in a steady scene). The thesis
# uses only Richman's base (line 946); this scene is for comparison (summary base.T_star, heat_flux).
model: kinetic_rz
grains: {count: 40, diameter: 2.3e-3, mass: 6.47e-6, restitution: 0.66}
cell: {radius: 7.0e-3, height: 40d}
walls:
  base: {model: kumaran, restitution: 0.70, rms_velocity: 0.2616}
  side: {model: jenkins_louge, restitution: 0.74}
  lid: {model: adiabatic}
forcing: {model: none}
closure: {model: jenkins_richman, g0: carnahan_starling_torquato}
numerics:
  grid: [7, 40]
  cycles: 40
  min_cycles: 4
  periodic_tol: 1.0e-4
  initial_temperature: 0.05     # m²/s² (T* ≈ 2.2): a hot start, close to the steady state
