# odofuse's own filter (default): one error-state Kalman filter over position, velocity,
# attitude (and optionally IMU biases), driven by the IMU, updated by VO relative motion and
# by GPS with a chi-square innovation gate, with vehicle constraints (non-holonomic, ZUPT).
# Its settings are fusion.joint.<part>.<key>, one part per mechanism: imu, gps, vo, speed,
# motion, prior, nhc, zupt, bias_fault, smoother (odofuse/fusion/joint/settings.py; e.g.
# fusion.joint.nhc.enabled=false, fusion.joint.imu.accel_noise_density_mps2_per_sqrt_hz=0.1).
defaults:
  - schema_joint
  - _self_
