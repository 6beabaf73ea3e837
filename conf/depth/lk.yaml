# Sparse stereo by Lucas-Kanade: each left keypoint tracked into the right image and back
# (11 px window, 5 pyramid levels, on its row). Faster than depth=ncc but fewer and biased
# disparities on KITTI (VO scale +0.5 % on 06); vo=klt pairs with depth=ncc.
# Settings: odofuse/vision/depth/lk.py (LkParams).
defaults:
  - schema_lk
  - _self_

win_px: 11
levels: 5
