# KLT VO preset (brings depth=ncc): up to 1500 Shi-Tomasi corners 15 px apart tracked frame
# to frame by pyramidal Lucas-Kanade (11 px window, forward-backward check), re-detected where
# tracks are lost, matched by track id; P3P-RANSAC then LM refinement. >= 10 Hz on one core.
defaults:
  - override /depth@_global_.depth: ncc

detector: klt
n_features: 1500
klt_min_distance_px: 15.0
klt_win_px: 11
refine: lm
