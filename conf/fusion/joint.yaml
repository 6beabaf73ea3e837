# odofuse's own filter (default): one error-state Kalman filter over position, velocity,
# attitude (and optionally IMU biases), driven by the IMU, updated by VO relative motion and
# by GPS with a chi-square innovation gate, with vehicle constraints (non-holonomic, ZUPT).
# Its settings live under fusion.joint.* (schema: odofuse/pipeline/fusion_params.py).
defaults:
  - schema_joint
  - _self_
