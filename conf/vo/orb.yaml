# Fast VO preset (brings depth=sparse; experiment=fast is the same): ORB 3000, no mutual check,
# t -> t+1 matching guided by the constant-velocity projection (20 px window; falls back to
# matching against all keypoints on the first pair, after a failure, or below 30 inliers).
defaults:
  - features: orb
  - refine: lm
  - override /depth@_global_.depth: sparse
  - _self_

features:
  n_features: 3000
  ratio: 0.8
  mutual: false
  guided_radius_px: 20.0
points:
  max_depth_baselines: 60.0
