# IMU noise burst (vibration, a pothole) from 10 s to 15 s, and 2 ms timestamp jitter.
name: imu_noise
imu:
  noise_burst_s: [[10.0, 15.0]]
  noise_burst_accel_mps2: 0.5
  noise_burst_gyro_radps: 0.02
  timestamp_jitter_s: 0.002
