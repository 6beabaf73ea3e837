# IMU accelerometer and gyro bias step at 10 s.
name: imu_bias
imu:
  bias_step_t_s: 10.0
  bias_step_accel_mps2: [0.2, -0.1, 0.0]
  bias_step_gyro_radps: [0.0, 0.0, 0.005]
