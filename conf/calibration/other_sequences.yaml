# Calibrate sensor sigmas on other drives than the one evaluated (no ground-truth leakage).
# Entries are read per dataset kind: synthetic -> seeds, kitti_odometry -> sequence ids,
# kitti_raw -> drive ids of the same date.
sequences: ["1"]
