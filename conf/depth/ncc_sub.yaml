# NCC row search with the patches sampled at the keypoint's sub-pixel position (the stereo of
# the default vo=klt_f2f and of vo=klt_dense): a disparity belongs to the tracked corner, not
# to its rounded pixel.
method: ncc
patch_radius_px: 3
ncc_subpixel: true
