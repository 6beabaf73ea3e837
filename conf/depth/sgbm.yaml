# Dense OpenCV StereoSGBM disparity (the thesis's choice); depth = fx * baseline / disparity.
# Settings: odofuse/vision/depth/sgbm.py (SgbmParams).
defaults:
  - schema_sgbm
  - _self_
