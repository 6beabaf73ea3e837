# KITTI raw "sync" layout: ${dataset.root}/<date>/<date>_drive_<drive>_sync/{image_00,image_01,oxts}
# with the date's calib_*.txt. Image folders are optional (OXTS-only drives run IMU/GPS steps).
name: kitti_raw
root: ???
date: "2011_09_30"
drive: "0020"
first: 0
last: null
step: 1
