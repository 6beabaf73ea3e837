# Sensor set: imu, gps, speed (the vehicle's forward speed: wheel speed, CAN bus). Steps for
# sensors outside the set are pruned from the DAG.
name: imu_gps_speed
use: [imu, gps, speed]
