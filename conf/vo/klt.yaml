# KLT VO preset (brings depth=ncc): up to 1500 Shi-Tomasi corners 15 px apart tracked frame
# to frame by pyramidal Lucas-Kanade (11 px window, forward-backward check), re-detected where
# tracks are lost, matched by track id; P3P-RANSAC then LM refinement. >= 10 Hz on one core.
defaults:
  - features: klt
  - refine: lm
  - override /depth@_global_.depth: ncc
  - _self_

features:
  n_features: 1500
  min_distance_px: 15.0
  win_px: 11
