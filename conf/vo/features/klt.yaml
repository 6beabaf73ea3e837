# Shi-Tomasi corners tracked by pyramidal Lucas-Kanade with re-detection, matched by track id.
# Settings: odofuse/vision/vo/settings.py (KltFeatures).
defaults:
  - schema_klt
  - _self_
