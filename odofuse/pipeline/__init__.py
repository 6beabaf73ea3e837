"""odofuse.pipeline."""
