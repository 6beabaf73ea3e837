# Where run folders and the shared step cache live. ODOFUSE_OUTPUT_DIR overrides the default;
# a relative path is taken from the folder odofuse was launched in and made absolute at
# launch, so nothing later depends on the working directory. Output paths never enter cache
# keys: moving the cache keeps its entries valid.
output_dir: ${oc.env:ODOFUSE_OUTPUT_DIR,outputs}
cache_dir: ${paths.output_dir}/cache
