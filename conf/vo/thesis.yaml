# The thesis's recipe: SIFT, ratio test, P3P-RANSAC, no refinement, no depth limits.
defaults:
  - override /depth@_global_.depth: sgbm

detector: sift
mutual: false
refine: none
reprojection_error_px: 2.0
max_depth_m: 1000000.0
min_depth_m: 0.0
