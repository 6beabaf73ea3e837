# The thesis's recipe: SIFT, ratio test, P3P-RANSAC, no refinement, no depth limits.
defaults:
  - features: sift
  - refine: none
  - override /depth@_global_.depth: sgbm
  - _self_

features:
  mutual: false
pnp:
  reprojection_error_px: 2.0
points:
  max_depth_m: 1000000.0
  min_depth_m: 0.0
