# Sensor set: vision, gps. Steps for sensors outside the set are pruned from the DAG.
name: vision_gps
use: [vision, gps]
