# Fast VO preset (pair with depth=sparse, or use experiment=fast): ORB 3000, no mutual check,
# t -> t+1 matching guided by the constant-velocity projection (20 px window; falls back to
# matching against all keypoints on the first pair, after a failure, or below 30 inliers).
detector: orb
n_features: 3000
ratio: 0.8
mutual: false
max_depth_baselines: 60.0
guided_radius_px: 20.0
