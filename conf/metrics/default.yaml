# Evaluation: the RPE frame delta and the KITTI devkit segment lengths (m).
rpe_delta_frames: 1
kitti_lengths_m: [100, 200, 300, 400, 500, 600, 700, 800]
