# @package _global_
# Robustness: each fault preset x sensor sets, against the clean run (faults=none).
# Run: python -m odofuse experiment=faults   (a multirun; the default 30 s synthetic drive)
# Windows are seconds from the first frame. On a real drive of 45 s or more use gps_outage
# ([15, 35] s) instead of gps_outage_synthetic ([8, 28] s), e.g.
#   python -m odofuse experiment=faults dataset=kitti_raw dataset.root=... \
#     dataset.date=2011_09_30 dataset.drive=0020 \
#     'hydra.sweeper.params.faults=none,gps_outage,gps_jumps,imu_bias,imu_noise' \
#     'hydra.sweeper.params.sensors=imu_gps,imu,gps'
# Faults combine: faults=gps_outage faults.vision.blackout_s=[[5,8]] faults.imu.bias_step_t_s=10
# The fault table of a finished sweep: python benchmarks/faults_table.py SWEEP_DIR (each fault
# against the clean job, faults=none, of the same sensor set, during and after each window).
experiment:
  name: faults
  description: fault injection x sensor sets

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      faults: none,gps_outage_synthetic,gps_jumps,vision_blackout,imu_bias,imu_noise
      sensors: imu_gps,vision_imu,vision_imu_gps
