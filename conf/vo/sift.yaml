# SIFT VO (the thesis's detector; brings depth=sgbm; pinned by experiment=thesis): SIFT, ratio
# test with a mutual check, P3P inside RANSAC, then a Levenberg-Marquardt refinement of the
# pose on all inliers (cv2.solvePnPRefineLM; vo/refine=stereo_ba for the two-frame stereo
# bundle adjustment).
defaults:
  - features: sift
  - refine: lm
  - override /depth@_global_.depth: sgbm
  - _self_
