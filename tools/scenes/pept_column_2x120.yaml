# The PEPT bed (thesis §3.6) as a laterally uniform steady column: adiabatic slip side wall, lid at
# 60 d, 2 × 120 cells (issue 8's steady column). afeea4e marches it (periodic_tol 1e-10 and
# -ts_adapt_dt_max 20 on its command line); today's code solves it (run it with
# --set walls.base.base_pressure=local, the wall pressure afeea4e's richman wall used).
model: kinetic_rz
grains: {count: 700, diameter: 5.0e-3, density: 2500.0, restitution: 0.91}
cell: {radius: 70.0e-3, height: 60d}
walls:
  base: {model: richman, restitution: 0.91, rms_velocity: 0.341}
  side: {model: adiabatic, slip: true}
  lid: {model: adiabatic}
forcing: {model: none}
closure: {model: jenkins_richman, g0: carnahan_starling_torquato}
numerics:
  grid: [2, 120]
  cycles: 60
  min_cycles: 4
  periodic_tol: 1.0e-10
  initial_temperature: 0.05
