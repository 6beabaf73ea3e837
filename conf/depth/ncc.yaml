# Sparse stereo by NCC row search: each left keypoint's 7x7 patch is compared with every right
# patch on its rectified row (uniqueness test, parabolic sub-pixel fit); no descriptors needed.
# The KLT VO preset's stereo (vo=klt depth=ncc). Settings: odofuse/vision/depth/ncc.py.
defaults:
  - schema_ncc
  - _self_

patch_radius_px: 3
