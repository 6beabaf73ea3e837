# SIFT keypoints detected and described in every frame, matched by descriptor (ratio test,
# optionally mutual best or guided by the constant-velocity projection).
# Settings: odofuse/vision/vo/settings.py (SiftFeatures).
defaults:
  - schema_sift
  - _self_
