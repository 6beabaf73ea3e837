# Sparse stereo: only the VO keypoints are matched along their rectified row (much faster).
# Settings: odofuse/vision/depth/sparse.py (SparseParams).
defaults:
  - schema_sparse
  - _self_
