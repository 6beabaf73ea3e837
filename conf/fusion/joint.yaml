# odofuse's own filter (default): one error-state Kalman filter over position, velocity,
# attitude (and optionally IMU biases), driven by the IMU, updated by VO relative motion and
# by GPS with a chi-square innovation gate, with vehicle constraints (non-holonomic, ZUPT).
estimator: joint
