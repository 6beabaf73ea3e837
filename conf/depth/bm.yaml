# Dense OpenCV StereoBM disparity (faster, more holes). Settings: odofuse/vision/depth/bm.py.
defaults:
  - schema_bm
  - _self_
