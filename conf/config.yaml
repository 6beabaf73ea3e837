# odofuse primary config. Every group below has a schema (odofuse/pipeline/config.py), so a
# misspelt key or a wrong type fails at compose time.
defaults:
  - base_config
  - sensors: vision_imu_gps
  - sigma: ground_truth
  - calibration: same_sequence  # the synthetic datasets choose other_seed (decision 0026)
  - fusion: joint
  - depth: ncc_sub
  - vo: klt_f2f
  - imu: default
  - gps: sps
  - faults: none
  - metrics: default
  - paths: default
  # after the sensor groups, so that a dataset can choose their options (dataset=euroc:
  # imu=truth_start); before experiment, whose choices win
  - dataset: synthetic
  - experiment: null
  - override hydra/launcher: local
  - override hydra/job_logging: odofuse
  - override hydra/hydra_logging: odofuse
  - _self_

seed: 0
mode: run  # run, report (report.run_dir), evaluate (eval.*) or cache (cache.*)

hydra:
  job:
    name: odofuse  # the log file (odofuse.log) and the help header
    chdir: false
  help:
    app_name: odofuse
    header: |
      odofuse: car odometry by fusing stereo vision, IMU and GPS (a cached Hydra pipeline).
      Usage: odofuse [group=option ...] [key=value ...]; -m sweeps comma-separated values.
  run:
    dir: ${paths.output_dir}/runs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: ${paths.output_dir}/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  callbacks:
    sweep_summary:
      _target_: odofuse.pipeline.callbacks.SweepSummary
