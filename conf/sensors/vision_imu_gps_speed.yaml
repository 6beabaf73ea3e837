# Sensor set: vision, imu, gps, speed (the vehicle's forward speed: wheel speed, CAN bus).
# Steps for sensors outside the set are pruned from the DAG.
name: vision_imu_gps_speed
use: [vision, imu, gps, speed]
