# Thesis ch. 6: square-wave amplitude modulation of the 11.1 kHz carrier, duty cycle 20 % and 40 %
# (configs/dem_am_square_dc40.yaml is the 40 % scene), with the DEM.
#   granpetsc sweep configs/sweeps/dem_am_duty.yaml -o out/dem_am
scene: ../dem_am_square_dc40.yaml
parameters:
  forcing.duty: [0.2, 0.4]
