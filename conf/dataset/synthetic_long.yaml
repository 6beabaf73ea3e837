# A long, realistic synthetic drive: ~2.2 km in 240 s at 10 Hz (2400 frames),
# five legs of accelerate-cruise-brake-stop with two turns each, road grades up to 6 %
# (a terrain of 250-800 m hills), 4 % superelevation in curves, an IMU of the OXTS RT3003
# class (datasheet noise, bias random walk; dataset.synthetic.imu.grade=tactical_mems or
# consumer_mems for the others) and 3 ms camera-time jitter. Half KITTI's image size
# (620 x 188, same field of view) keeps rendering and VO affordable. Generated once and
# cached under paths.cache_dir like the default drive. Pair it with
# gps.error_model=gauss_markov for time-correlated GPS errors.
# Sigmas are calibrated on the drive of the next seed (calibration=other_seed), so a run uses
# no ground truth of the drive it scores; calibration=same_sequence calibrates on the drive itself.
defaults:
  - override /calibration@_global_.calibration: other_seed

name: synthetic
date: "2030_01_01"
drive: "0001"
synthetic:
  camera:
    image_width_px: 620
    image_height_px: 188
    fx_px: 359.428
    fy_px: 359.428
    cx_px: 303.346
    cy_px: 92.358
    frame_jitter_std_s: 0.003
  route:
    n_frames: 2400
    legs: 5
    max_speed_mps: 15.0
    max_grade_pct: 6.0
    max_bank_pct: 4.0
  imu:
    grade: oxts_rt3003
  # wheel speed (sensors=imu_gps_speed): 1 % scale error, 0.05 m/s white noise per sample
  speed:
    scale_error: 0.01
    noise_std_mps: 0.05
