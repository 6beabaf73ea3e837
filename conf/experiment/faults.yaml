# @package _global_
# Robustness: each fault preset x sensor sets, against the clean run (faults=none).
# Run: python -m odofuse experiment=faults   (a multirun)
experiment:
  name: faults
  description: fault injection x sensor sets

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      faults: none,gps_outage,gps_jumps,vision_blackout,imu_bias
      sensors: imu_gps,vision_imu,vision_imu_gps
