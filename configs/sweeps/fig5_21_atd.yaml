# Thesis Fig. 5.21, ATD-Jenkins side: configs/highfreq_atd_jenkins.yaml (80 grains, V_b* = 1.17,
# static Jenkins–Louge base in the shaking frame) over the drive frequency, 55 Hz to 11.11 kHz.
# The bed relaxes in a time about fixed in seconds, so each point may declare its periodic state
# only after 1.4 s of drive (numerics.min_cycles = ⌈1.4 s · f⌉, cycles = 2 × that), as
# tools/edmd_frequency_series.py --atd does (--atd-settle 1.4): the 55 Hz run with Anderson
# acceleration passes periodic_tol after 75 cycles (1.36 s), within 1.2 % (T*(z*)) of a 150-cycle
# plain march. The kHz points are long: ~105 time steps a cycle at 55-1760 Hz, so the 5 and
# 11.11 kHz points need 7 000 and 15 554 cycles (see tools/results/fig5_21.md for the cost).
#   granpetsc sweep configs/sweeps/fig5_21_atd.yaml -o out/fig5_21_atd --jobs 2
#   granpetsc sweep collect out/fig5_21_atd
#   granpetsc plot out/fig5_21_atd --y base.T_star
scene: ../highfreq_atd_jenkins.yaml
mode: zip
parameters:
  forcing.frequency: [55.0, 110.0, 440.0, 1760.0, 5000.0, 11110.0]
  numerics.min_cycles: [77, 154, 616, 2464, 7000, 15554]
  numerics.cycles: [154, 308, 1232, 4928, 14000, 31108]
