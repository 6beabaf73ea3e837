# NCC row search with the patches sampled at the keypoint's sub-pixel position (the stereo of
# the default vo=klt_f2f and of vo=klt_dense): a disparity belongs to the tracked corner, not
# to its rounded pixel.
defaults:
  - ncc
  - _self_

subpixel: true
