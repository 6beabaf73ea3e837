# Sensor set: gps. Steps for sensors outside the set are pruned from the DAG.
name: gps
use: [gps]
