# Sensor set: vision. Steps for sensors outside the set are pruned from the DAG.
name: vision
use: [vision]
