# The odofuse step DAG, declared as data (kedro-style: nodes are plain functions, the
# wiring lives here). For each step:
#   fn:       import path "module:function" of a pure function (inputs..., cfg) -> artefact
#   inputs:   upstream steps
#   optional: the inputs that may be pruned by the sensor set (passed as None then)
#   config:   dotted config keys whose resolved values enter the step's cache key and are
#             handed to the function (and nothing else of the config)
#   version:  bump when the function's results change for the same inputs and config
#   requires: the step runs only when the sensor set contains one of these sensors
#   cache:    false for steps that are cheap or lazy (the dataset reader: its content is
#             fingerprinted instead; depth: a source evaluated inside vo); they still get keys
steps:
  dataset:
    fn: odofuse.pipeline.steps:load_dataset
    inputs: []
    config: [dataset]
    version: 2
    cache: false
  depth:
    fn: odofuse.pipeline.steps:depth_step
    inputs: [dataset]
    config: [depth, faults.vision]
    version: 1
    requires: [vision]
    cache: false  # a lazy source: the dense maps are computed inside vo on a vo cache miss
  vo:
    fn: odofuse.pipeline.steps:vo_step
    inputs: [dataset, depth]
    config: [vo, depth, faults.vision]
    version: 2
    requires: [vision]
  gps:
    fn: odofuse.pipeline.steps:gps_step
    inputs: [dataset]
    config: [gps, faults.gps, seed]
    version: 3
  imu:
    fn: odofuse.pipeline.steps:imu_step
    inputs: [dataset, gps]
    config: [imu, faults.imu, seed]
    version: 2
    requires: [imu]
  calibration:
    fn: odofuse.pipeline.steps:calibration_step
    inputs: [dataset, vo, imu, gps]
    optional: [vo, imu]
    config: [sigma, calibration, sensors]
    version: 3
  fusion:
    fn: odofuse.pipeline.steps:fusion_step
    inputs: [dataset, vo, imu, gps, calibration]
    optional: [vo, imu]
    config: [fusion, sensors, seed]
    version: 3
  metrics:
    fn: odofuse.pipeline.steps:metrics_step
    inputs: [dataset, vo, imu, gps, fusion, calibration]
    optional: [vo, imu]
    config: [sensors, metrics, faults, gps.outages_s]
    version: 4
  report:
    fn: odofuse.pipeline.steps:report_step
    inputs: [dataset, metrics, calibration]
    config: [report, sensors, experiment]
    version: 2
