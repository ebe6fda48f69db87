# Calibration of the drive amplitude a0 of the thesis ch. 4 cells (ATD-Jenkins, 38.2 Hz; the thesis
# does not give a0): the two cells side by side (mode zip), each at its own grid, over a0 around the
# value where the mean dilute sound speed c* is 1.17 (thesis §4.2b). Then
#   granpetsc sweep configs/sweeps/nmr_38hz_calibration.yaml -o out/nmr_calibration --jobs 2
#   granpetsc sweep collect out/nmr_calibration
#   .venv/bin/python tools/calibrate_amplitude.py out/nmr_calibration/table.csv --target 1.17
# prints a0 per cell for both averages (sound_speed_star_mean_column, the thesis's, and
# sound_speed_star_mean over the continuum region).
scene: ../nmr_38hz.yaml
mode: zip
parameters:
  cell.radius: [4.5e-3, 4.5e-3, 4.5e-3, 4.5e-3, 4.5e-3, 9.0e-3, 9.0e-3, 9.0e-3, 9.0e-3, 9.0e-3]
  numerics.grid: [[8, 32], [8, 32], [8, 32], [8, 32], [8, 32],
                  [16, 32], [16, 32], [16, 32], [16, 32], [16, 32]]
  forcing.amplitude: [2.4e-3, 2.55e-3, 2.7e-3, 2.85e-3, 3.0e-3,
                      0.6e-3, 0.7e-3, 0.8e-3, 0.9e-3, 1.0e-3]
