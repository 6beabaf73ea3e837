# Headline ATE alignment (none, se3, sim3, origin), RPE frame delta, KITTI segment lengths.
ate_align: se3
rpe_delta_frames: 1
