# Sensor set: vision, imu. Steps for sensors outside the set are pruned from the DAG.
name: vision_imu
use: [vision, imu]
