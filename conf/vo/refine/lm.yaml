# Levenberg-Marquardt refinement of the pose on all RANSAC inliers (cv2.solvePnPRefineLM);
# vo.refine.inlier_ratio > 0 adds a second pass without the inliers beyond that multiple of
# the median reprojection error. Settings: odofuse/vision/vo/settings.py (LmRefine).
defaults:
  - schema_lm
  - _self_
