# The odofuse step DAG, declared as data (kedro-style: nodes are plain functions, the
# wiring lives here). For each step:
#   fn:       import path "module:function" of a pure function (inputs..., cfg) -> artefact
#   inputs:   upstream steps
#   optional: the inputs that may be pruned by the sensor set (passed as None then)
#   config:   dotted config keys whose resolved values enter the step's cache key and are
#             handed to the function (and nothing else of the config); runtime.* keys
#             (threads, progress) are handed over but enter no key: they change no result
#   version:  optional, a manual override (default 0): the cache keys already carry the
#             fingerprint of each step's code and of the numeric libraries' versions
#             (odofuse/pipeline/codehash.py), so an edit reruns the steps it reaches; set a
#             version only for a change the fingerprints cannot see (data outside the code)
#   params:   config key -> the library's parameter dataclass (or a function) that validates
#             it; every active step's settings are built from these when the run starts,
#             before any step runs
#   key:      optional "module:function" mapping the step's config to what its cache key
#             covers (default: the config itself)
#   requires: the step runs only when the sensor set contains one of these sensors
#   cache:    false for steps that are cheap or lazy (the dataset reader: its content is
#             fingerprinted instead; depth: a source evaluated inside vo); they still get keys
steps:
  dataset:
    fn: odofuse.pipeline.steps.sources:load_dataset
    inputs: []
    config: [dataset, paths.cache_dir, runtime.threads]
    params:
      dataset.synthetic: odofuse.sim.params:SyntheticParams
    key: odofuse.pipeline.steps.sources:dataset_key_config  # the cache folder is no content
    cache: false
  depth:
    fn: odofuse.pipeline.steps.sources:depth_step
    inputs: [dataset]
    config: [depth, faults.vision]
    params:
      depth: odofuse.pipeline.vision_params:depth_params  # the chosen method's settings
      faults.vision: odofuse.core.faults:VisionFaults
    requires: [vision]
    cache: false  # a lazy source: the dense maps are computed inside vo on a vo cache miss
  vo:
    fn: odofuse.pipeline.steps.sources:vo_step
    inputs: [dataset, depth]
    config: [vo, depth, faults.vision, runtime.threads]  # depth, vo.features, vo.refine:
    # one schema per option, so the key holds only the chosen options' settings
    params:
      vo: odofuse.pipeline.vision_params:vo_params  # the chosen parts' settings
    requires: [vision]
  gps:
    fn: odofuse.pipeline.steps.gps:gps_step
    inputs: [dataset]
    config: [gps, faults.gps, seed]
    params:
      gps: odofuse.core.gnss:GpsParams
      faults.gps: odofuse.core.faults:GpsFaults
    key: odofuse.pipeline.steps.gps:gps_key_config  # and the NMEA log's content (gps.nmea_path)
    requires: [gps, imu]  # the IMU's initial position and heading come from the fixes
  imu:
    fn: odofuse.pipeline.steps.imu:imu_step
    inputs: [dataset, gps]
    config: [imu, faults.imu, seed]
    params:
      imu: odofuse.core.imu:ImuParams
      faults.imu: odofuse.core.faults:ImuFaults
    requires: [imu]
  calibration:
    fn: odofuse.pipeline.steps.calibration:calibration_step
    inputs: [dataset, vo, imu, gps]
    optional: [vo, imu, gps]
    config: [sigma, calibration, sensors]
    variants:  # calibration.sequences: the same upstream steps on each of those drives
      others:
        over: calibration.sequences
        steps: [dataset, vo, imu, gps]
        config: odofuse.pipeline.variants:variant_config
  fusion:
    fn: odofuse.pipeline.steps.fusion:fusion_step
    inputs: [dataset, vo, imu, gps, calibration]
    optional: [vo, imu, gps]
    config: [fusion, sensors, seed]
    params:
      fusion: odofuse.pipeline.fusion_params:fusion_params
    key: odofuse.pipeline.fusion_params:fusion_key_config  # the chosen estimator's settings
  metrics:
    fn: odofuse.pipeline.steps.metrics:metrics_step
    inputs: [dataset, vo, imu, gps, fusion, calibration]
    optional: [vo, imu, gps]
    config: [sensors, metrics, faults, gps.outages_s]
    params:
      faults: odofuse.core.faults:FaultParams
      metrics: odofuse.core.standard_metrics:MetricsParams
  report:
    fn: odofuse.pipeline.steps.report:report_step
    inputs: [dataset, metrics, calibration]
    config: [report, sensors, experiment, fusion.estimator]
