# Sweeps on an existing Ray cluster (pip install -e ".[ray]"; Ray >= 2.61 needs a token first:
# `ray get-auth-token --generate`, copied to every node; then `ray start --head` on one node,
# `ray start --address=HEAD:PORT` on the others). The address comes from RAY_ADDRESS (or
# hydra.launcher.ray.init.address=HOST:PORT). paths.cache_dir must be on a file system that
# every node shares. Plain hydra/launcher=ray starts a private local Ray instance instead.
defaults:
  - ray

ray:
  init:
    address: ${oc.env:RAY_ADDRESS,auto}
    object_store_memory: null
  remote:
    num_cpus: 1
