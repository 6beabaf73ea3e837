# EuRoC MAV, a sequence in the ASL layout (MH_01_easy/mav0): cam0/cam1 (data.csv and
# data/<ns>.png, 752x480 grayscale at 20 Hz), imu0 (data.csv at 200 Hz), and
# state_groundtruth_estimate0 (data.csv), each with its sensor.yaml: T_BS, intrinsics,
# radial-tangential distortion, resolution. The pair is rectified with OpenCV and each
# image remapped as it is read; the frame clock is cam0's stamps (frames before the truth
# starts are left out), each frame's IMU sample the mean of the 200 Hz samples around it.
# No GPS: sensors=vision or vision_imu. The platform is a MAV, so the fusion step turns
# the car-only constraints (non-holonomic, zero-velocity updates, mounting angles) off,
# and the IMU starts from the truth's first pose (imu=truth_start; metrics.json records
# both). dataset.path: the sequence folder (holding mav0) or mav0 itself.
defaults:
  - override /imu@_global_.imu: truth_start

name: euroc
path: ???
first: 0
last: null
step: 1
