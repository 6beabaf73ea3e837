# The thesis's cascaded particle filters (method.md section 6). Position: IMU predict, VO
# update, resample, mean; then predict from that fused track, GPS update, resample, mean.
# Orientation: VO predict, IMU update, resample, mean. fusion.particles sets every stage.
# Its settings live under fusion.cascade.* (schema: odofuse/pipeline/fusion_params.py).
defaults:
  - schema_cascade
  - _self_
