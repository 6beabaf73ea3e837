# IMU dead reckoning as `default`, started from the ground truth's first pose and velocity
# (init_source=ground_truth): for a dataset without GPS (dataset=euroc selects it), where
# no fix gives the heading and velocity. The run records the start (metrics.json
# info.imu_init); relative models are anchored on the true first pose as vision is.
defaults:
  - default
  - _self_

init_source: ground_truth
