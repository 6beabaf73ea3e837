"""odofuse.io."""
