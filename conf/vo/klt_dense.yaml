# Dense KLT VO preset (brings depth=ncc_sub): up to 2000 Shi-Tomasi corners 10 px apart tracked
# by pyramidal Lucas-Kanade (9 px window; a track whose LK residual exceeds 3x the frame's
# median is dropped), P3P-RANSAC (2 px), LM refinement, then a second LM pass without the
# inliers beyond 2x the median reprojection error. 10-18 Hz on one core; about half the
# one-frame error of vo=sift on seven synthetic worlds, better on KITTI 06 and 0039, but a
# pitch drift on dataset=synthetic_long (docs/decisions/0001-default-vo-klt-f2f.md), so not the default.
defaults:
  - features: klt
  - refine: lm
  - override /depth@_global_.depth: ncc_sub
  - _self_

features:
  n_features: 2000
  min_distance_px: 10.0
  win_px: 9
  err_ratio: 3.0
pnp:
  reprojection_error_px: 2.0
refine:
  inlier_ratio: 2.0
