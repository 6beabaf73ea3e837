# Default dataset: a synthetic KITTI-raw-format drive that odofuse renders itself from
# `seed` (stereo images, OXTS IMU/GPS records, calibration), cached under paths.cache_dir.
# It is read back by the same reader as real KITTI raw data. No download.
name: synthetic
date: "2030_01_01"
drive: "0001"
