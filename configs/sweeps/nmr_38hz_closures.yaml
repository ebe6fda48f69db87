# Thesis ch. 4 (Fig. 4.9, 4.10): ATD-Jenkins against ATD-Garzo on the 38.2 Hz model cell
# (nmr_38hz.yaml, R = 9.0 mm) at the calibrated drive amplitude a0 = 0.816 mm (ATD-Jenkins mean
# c* = 1.17 over the column, configs/sweeps/nmr_38hz_calibration.yaml) and around it.
#   granpetsc sweep configs/sweeps/nmr_38hz_closures.yaml -o out/nmr_closures
#   granpetsc plot out/nmr_closures --y sound_speed_star_mean_column
scene: ../nmr_38hz.yaml
parameters:
  closure.model: [jenkins_richman, garzo_dufty]
  forcing.amplitude: [0.7e-3, 0.816e-3, 0.9e-3]
