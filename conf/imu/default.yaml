# IMU dead reckoning: bias from the readings at rest (auto-detected start interval), attitude
# from integrated angular rate, gravity removed in the level frame, trapezoid integration.
# The initial velocity and heading come from the first GPS fixes (never ground truth unless
# init_source=ground_truth, which the run records).
bias: rest
# a rest bias is kept only where it lies beyond its own noise at this probability (a few
# seconds of a navigation-grade gyro at rest measure only its noise); null keeps it always
bias_test_prob: 0.999
init_source: gps
integration: trapezoid
# The IMU's rotation in the car: `given` (mount_rpy_deg, roll/pitch/yaw in deg; zero = the
# IMU's axes are the car's) or `estimate` (in-motion alignment: roll/pitch from gravity, yaw
# from the GPS course and the non-holonomic constraint; needs GPS). The samples are turned
# into the car frame before use; metrics.json info.imu_mounting records the rotation.
mounting: given
mount_rpy_deg: [0.0, 0.0, 0.0]
