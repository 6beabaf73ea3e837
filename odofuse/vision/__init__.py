"""odofuse.vision."""
