# No refinement: the P3P-RANSAC pose as it is (the thesis's recipe).
defaults:
  - schema_none
  - _self_
