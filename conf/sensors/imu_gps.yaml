# Sensor set: imu, gps. Steps for sensors outside the set are pruned from the DAG.
name: imu_gps
use: [imu, gps]
