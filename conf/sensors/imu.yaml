# Sensor set: imu. Steps for sensors outside the set are pruned from the DAG.
name: imu
use: [imu]
