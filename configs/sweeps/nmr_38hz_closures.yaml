# Thesis ch. 4 (Fig. 4.9, 4.10): ATD-Jenkins against ATD-Garzo on the 38.2 Hz cell, at the chosen
# drive amplitude and around it (the thesis does not give it; its check is a mean c* of 1.1-1.2).
#   granpetsc sweep configs/sweeps/nmr_38hz_closures.yaml -o out/nmr_closures
#   granpetsc plot out/nmr_closures --y sound_speed_star_mean
scene: ../nmr_38hz.yaml
parameters:
  closure.model: [jenkins_richman, garzo_dufty]
  forcing.amplitude: [1.0e-3, 1.5e-3, 2.0e-3]
