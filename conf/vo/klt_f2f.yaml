# Default VO (brings depth=ncc_sub): frame-to-frame KLT. Up to 2000 Shi-Tomasi corners 10 px
# apart are detected in every frame and tracked into the next one only (pyramidal
# Lucas-Kanade, 7 px window, forward-backward check; a track whose LK residual exceeds 3x the
# frame's median is dropped), then P3P-RANSAC (2 px), LM refinement and a second LM pass
# without the inliers beyond 2x the median reprojection error. 10-20 Hz on one core; more
# accurate than vo=sift on KITTI 06, drive 0039 and the synthetic drives (docs/vo_klt.md).
defaults:
  - override /depth@_global_.depth: ncc_sub

detector: klt
n_features: 2000
klt_min_distance_px: 10.0
klt_win_px: 7
klt_max_age: 1
klt_err_ratio: 3.0
reprojection_error_px: 2.0
lm_inlier_ratio: 2.0
refine: lm
