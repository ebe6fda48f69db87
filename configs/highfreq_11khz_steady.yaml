# Thesis ch. 5, Table 5-1 row 4, continuum steady model (SSM-Jenkins): 40 mustard seeds
# (d = 2.3 mm, m = 6.47 mg, e = 0.66) in the R = 7 mm cell, base vibrated at 11.11 kHz with
# 0.74 m/s peak-to-peak velocity. A drive this fast is not resolved in time: the base is a static
# Richman wall (thesis Eq. 3.34) with the drive's rms velocity V = 0.37/√2 = 0.2616 m/s and
# e_b = 0.70, the side wall a static dissipative wall (e_w = 0.74; Eq. 3.36 with V_h = 0, identical
# to Jenkins–Louge Eq. 4.2), an adiabatic lid at 40d as in the DEM scene dem_highfreq_11khz.yaml.
# The run stops at the steady state (status "steady"); base.heat_flux in summary.json is the
# frequency-independent hard-sphere prediction that tools/dem_frequency_sweep.py sets beside the DEM.
# The base pressure is the bed's weight (Eq. 3.35, base_pressure auto = weight on a steady base;
# before issue 11 the local wall pressure: T0* 2.070, now 2.084).
model: kinetic_rz
grains: {count: 40, diameter: 2.3e-3, mass: 6.47e-6, restitution: 0.66}
cell: {radius: 7.0e-3, height: 40d}
walls:
  base: {model: richman, restitution: 0.70, rms_velocity: 0.2616}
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
