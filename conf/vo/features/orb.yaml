# ORB keypoints detected and described in every frame, matched by descriptor (Hamming).
# Settings: odofuse/vision/vo/settings.py (OrbFeatures).
defaults:
  - schema_orb
  - _self_
