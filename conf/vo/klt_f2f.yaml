# Default VO (brings depth=ncc_sub, through vo=klt_dense): frame-to-frame KLT, vo=klt_dense
# with fresh corners in every frame. Up to 2000 Shi-Tomasi corners 10 px apart are detected
# in every frame and tracked into the next one only (pyramidal Lucas-Kanade, 7 px window,
# forward-backward check; a track whose LK residual exceeds 3x the frame's median is
# dropped), then P3P-RANSAC (2 px) over every corner with a depth, LM refinement on the
# near ones (within 40 baselines) and a second LM pass without the inliers beyond 2x the
# median reprojection error, with the far ones as bearings (vo.points.far=bearing: they fix
# the rotation, the near ones the distance; docs/decisions/0024-far-points-as-bearings.md).
# 20-30 Hz on one core on KITTI (docs/decisions/0001-default-vo-klt-f2f.md).
defaults:
  - klt_dense
  - _self_

features:
  win_px: 7
  max_age: 1
points:
  far: bearing
