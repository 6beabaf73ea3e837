# @package _global_
# Ablation: sensor sets x estimators x particle counts x resampling schemes, one sweep.
# Run: python -m odofuse experiment=ablation   (it is a multirun; 2 jobs at a time)
# Particle counts and resampling act on the cascade only: the other estimators ignore them
# and leave them out of their fusion cache key, so each distinct fusion is computed once
# (their jobs report the same figures). The sweep report ranks all jobs.
experiment:
  name: ablation
  description: sensors x estimator x particles x resampling

hydra:
  mode: MULTIRUN
  sweeper:
    params:
      sensors: imu_gps,vision_imu,vision_imu_gps
      fusion: joint,cascade,ekf,ukf
      fusion.particles: 200,1000
      fusion.resampling: systematic,residual
