# Where run folders and the shared step cache live. Absolute paths, fixed at launch, so that
# nothing depends on the working directory later. ODOFUSE_OUTPUT_DIR overrides the default.
output_dir: ${oc.env:ODOFUSE_OUTPUT_DIR,${hydra:runtime.cwd}/outputs}
cache_dir: ${paths.output_dir}/cache
