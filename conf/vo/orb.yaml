# Fast VO preset (pair with depth=sparse, or use experiment=fast): ORB 3000, no mutual check.
detector: orb
n_features: 3000
ratio: 0.8
mutual: false
max_depth_baselines: 60.0
