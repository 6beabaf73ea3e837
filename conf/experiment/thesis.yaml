# @package _global_
# Reproduce the thesis: its cascaded particle filters, SIFT + SGBM VO, sigmas from ground
# truth, all three sensors. Prints its Tables 4-7 layout beside the thesis's own figures.
defaults:
  - override /sensors: vision_imu_gps
  - override /sigma: ground_truth
  - override /fusion: cascade
  - override /vo: sift
  - override /depth: sgbm

experiment:
  name: thesis
  description: thesis cascade (IMU predict, VO update; fused predict, GPS update; VO/IMU orientation)
