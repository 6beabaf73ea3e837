# Sensor set: vision, imu, gps. Steps for sensors outside the set are pruned from the DAG.
name: vision_imu_gps
use: [vision, imu, gps]
