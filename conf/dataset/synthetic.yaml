# Default dataset: a synthetic KITTI-raw-format drive that odofuse renders itself from
# `seed` (stereo images, OXTS IMU/GPS records, calibration), cached under paths.cache_dir.
# It is read back by the same reader as real KITTI raw data. No download.
# Sigmas are calibrated on the drive of the next seed (calibration=other_seed), so a run uses
# no ground truth of the drive it scores; calibration=same_sequence calibrates on the drive itself.
defaults:
  - override /calibration@_global_.calibration: other_seed

name: synthetic
date: "2030_01_01"
drive: "0001"
