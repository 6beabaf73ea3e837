# A synthetic highway: 30 s at 10 Hz (300 frames) at 27 m/s (97 km/h) from the first frame,
# 2.7 m between frames, two gentle curves and grades up to 3 %, a 24 m carriageway with guard
# rails and lamp posts at its edges and sparse houses 25-90 m off, so that most texture
# VO sees is far (the regime where sub-pixel disparity decides the distance scale). KITTI's
# image size, an IMU of the OXTS RT3003 class and 3 ms camera-time jitter. Generated once and
# cached under paths.cache_dir like the default drive.
# Sigmas are calibrated on the drive of the next seed (calibration=other_seed), so a run uses
# no ground truth of the drive it scores; calibration=same_sequence calibrates on the drive itself.
defaults:
  - override /calibration@_global_.calibration: other_seed

name: synthetic
date: "2030_01_01"
drive: "0001"
synthetic:
  camera:
    frame_jitter_std_s: 0.003
  route:
    road: highway
    n_frames: 300
    max_speed_mps: 27.0
    rest_start_s: 0.0
    max_grade_pct: 3.0
  imu:
    grade: oxts_rt3003
