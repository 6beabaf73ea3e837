# The default launcher of -m sweeps: joblib (loky processes), 2 jobs at a time on 2 cores.
# Each job limits OpenCV/BLAS threads to runtime.threads. Use hydra/launcher=ray_cluster for a
# running Ray cluster.
defaults:
  - joblib

n_jobs: 2
backend: loky
