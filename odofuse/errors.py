"""Exception hierarchy: every package raises its own subclass of :class:`OdofuseError`."""

from __future__ import annotations


class OdofuseError(Exception):
    """Base class of every error odofuse raises on purpose (caught by ``__main__``)."""


class DataFormatError(OdofuseError):
    """A file is missing, unreadable or malformed. The message names the file and line."""

    def __init__(self, message: str, path: object = None, line: int | None = None) -> None:
        where = ""
        if path is not None:
            where = f"{path}"
            if line is not None:
                where += f":{line}"
            where += ": "
        super().__init__(where + message)
        self.path = path
        self.line = line


class MissingDataError(OdofuseError):
    """A step needs something (images, IMU, GPS, ground truth) the dataset does not have."""


class ConfigError(OdofuseError):
    """A configuration value is invalid (unknown GPS service, accuracy unit, ...)."""


class VisionError(OdofuseError):
    """Visual odometry or depth failed in a way that cannot be carried over."""


class FusionError(OdofuseError):
    """An estimator was given inconsistent inputs."""


class CacheError(OdofuseError):
    """A cache entry is corrupt or cannot be written."""
