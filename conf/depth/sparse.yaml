# Sparse stereo: only the VO keypoints are matched along their rectified row (much faster).
method: sparse
