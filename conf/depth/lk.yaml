# Sparse stereo by Lucas-Kanade: each left keypoint tracked into the right image and back
# (11 px window, 5 pyramid levels, on its row); for the KLT VO preset (vo=klt).
method: lk
lk_win_px: 11
lk_levels: 5
