# odofuse primary config. Every group below has a schema (odofuse/pipeline/config.py), so a
# misspelt key or a wrong type fails at compose time.
defaults:
  - base_config
  - dataset: synthetic
  - sensors: vision_imu_gps
  - sigma: ground_truth
  - calibration: same_sequence
  - fusion: joint
  - depth: sgbm
  - vo: sift
  - imu: default
  - gps: sps
  - faults: none
  - metrics: default
  - paths: default
  - experiment: null
  - override hydra/launcher: local
  - _self_

seed: 0
mode: run

hydra:
  job:
    chdir: false
  run:
    dir: ${paths.output_dir}/runs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: ${paths.output_dir}/multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
    subdir: ${hydra.job.num}
  callbacks:
    sweep_summary:
      _target_: odofuse.pipeline.callbacks.SweepSummary
