# IMU dead reckoning: bias from the readings at rest (auto-detected start interval), attitude
# from integrated angular rate, gravity removed in the level frame, trapezoid integration.
# The initial velocity and heading come from the first GPS fixes (never ground truth unless
# init_source=ground_truth, which the run records).
bias: rest
init_source: gps
integration: trapezoid
