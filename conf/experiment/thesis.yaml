# @package _global_
# Reproduce the thesis: its cascaded particle filters, SIFT + SGBM VO, sigmas from the
# evaluated drive's own ground truth, all three sensors. Prints its Tables 4-7 layout beside
# the thesis's own figures.
# Its GPS is RTK-grade (KITTI's OXTS RT3003; the thesis's GPS RMS is 0.0703 m, std 0.0404):
# gps=rtk here; override with gps=sps for a phone-grade receiver.
defaults:
  - override /sensors: vision_imu_gps
  - override /sigma: ground_truth
  - override /calibration: same_sequence  # the thesis calibrates on the evaluated drive
  - override /fusion: cascade
  - override /vo: sift
  - override /depth: sgbm
  - override /gps: rtk

gps:
  error_model: white  # the thesis's GPS errors: independent per fix

sigma:
  about: mean  # the thesis's sigma: the std of each error, about its mean
  vision_horizon_s: 0.0  # and VO's over one frame

experiment:
  name: thesis
  description: thesis cascade (IMU predict, VO update; fused predict, GPS update; VO/IMU orientation)
