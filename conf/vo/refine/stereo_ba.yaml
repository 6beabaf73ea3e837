# Two-frame stereo bundle adjustment of the pose and the inlier points (left and right
# reprojection in both frames, Huber loss). Settings: odofuse/vision/vo/settings.py.
defaults:
  - schema_stereo_ba
  - _self_
