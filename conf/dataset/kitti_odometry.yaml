# KITTI odometry benchmark layout: ${dataset.root}/dataset/sequences/NN/{image_0,image_1,calib.txt,times.txt}
# and ${dataset.root}/dataset/poses/NN.txt. IMU and GPS come from the raw drive the sequence was
# cut from, when dataset.raw_root points at KITTI raw data (sequence 03 has none).
name: kitti_odometry
root: ???
sequence: "06"
raw_root: null
first: 0
last: null
step: 1
