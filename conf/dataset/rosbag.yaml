# A ROS 1 .bag file or a ROS 2 bag folder (sqlite3 or MCAP), read with rosbags (no ROS
# install). Topics default to kitti2bag's names; a topic the bag lacks is absent, and one
# the sensor set needs is an error listing the bag's topics. The frame clock is the left
# camera's header stamps (else the IMU's); IMU, GNSS and speed are put on it by nearest
# stamp. Calibration comes from CameraInfo and /tf_static, else from Kalibr's camchain.yaml.
# speed: TwistStamped, TwistWithCovarianceStamped (twist.linear.x at the header stamp) or
# std_msgs Float64/Float32 (at the record time). truth: PoseStamped or Odometry, or a
# reference receiver's NavSatFix (positions only, without images: rotation figures are left
# out and metrics.json info.truth says "positions only: no orientation truth").
name: rosbag
path: ???
topics:
  left: /kitti/camera_gray_left/image_raw
  right: /kitti/camera_gray_right/image_raw
  left_info: /kitti/camera_gray_left/camera_info
  right_info: /kitti/camera_gray_right/camera_info
  imu: /kitti/oxts/imu
  gnss: /kitti/oxts/gps/fix
  speed: /kitti/oxts/gps/vel
  truth: /kitti/oxts/pose
kalibr:
  camchain: null
  imu: null
# a message with a repeated header stamp or non-finite values: error (naming the topic)
# or skip (left out, counted in a warning)
on_bad_sample: error
first: 0
last: null
step: 1
