# Evaluation: the RPE frame delta and the KITTI devkit segment lengths (m).
rpe_delta_frames: 1
kitti_lengths_m: [100, 200, 300, 400, 500, 600, 700, 800]
# The truth of OXTS records the logger filled in (made up; frames 0-11 of sequence 06):
# drop = not scored, relative models anchored at the first frame with real truth;
# keep = scored as the dataset gives it (the KITTI benchmark's way).
filled_truth: drop
