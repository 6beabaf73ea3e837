"""A sensor model's name as a value: the sensors it fuses and whether it is the causal track.

``metrics.json``, the trajectory files and the tables key models by their text
(``vision_imu_gps``, ``imu_gps.causal``); the code asks a :class:`ModelName` what it is
(``name.uses("gps")``, ``name.absolute``, ``name.causal``) instead of splitting that text.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, replace

from odofuse.errors import ConfigError

__all__ = ["SENSORS", "CAUSAL", "ModelName"]

SENSORS = ("vision", "imu", "gps", "speed")
"""The sensor names, in the order a model's name joins them (``vision_imu_gps_speed``)."""

CAUSAL = ".causal"
"""Suffix of a fused model's causal (forward, online) track in a model's text: ``imu_gps`` is
the estimator's output (smoothed when its ``n_smoother_passes`` figure is 1),
``imu_gps.causal`` the estimate each frame had when it was processed."""


@dataclass(frozen=True, order=True)
class ModelName:
    """The sensors a model uses, in :data:`SENSORS` order, and whether it is a causal track.

    Attributes
    ----------
    sensors : tuple of sensor names (non-empty, no repeats; stored in :data:`SENSORS` order).
    causal : True for the causal track of a fused model (``<sensors>.causal``).
    """

    sensors: tuple[str, ...]
    causal: bool = False

    def __post_init__(self) -> None:
        bad = [s for s in self.sensors if s not in SENSORS]
        if bad or not self.sensors or len(set(self.sensors)) != len(self.sensors):
            raise ConfigError(f"model name: sensors must be distinct, non-empty and among "
                              f"{', '.join(SENSORS)}, got {list(self.sensors)}")
        object.__setattr__(self, "sensors", tuple(s for s in SENSORS if s in self.sensors))

    @classmethod
    def of(cls, sensors: Iterable[str], causal: bool = False) -> ModelName:
        """The model fusing ``sensors`` (any order)."""
        return cls(tuple(sensors), causal)

    @classmethod
    def parse(cls, text: str) -> ModelName:
        """The model a text names (``"vision_imu_gps"``, ``"imu_gps.causal"``).

        Raises
        ------
        ConfigError
            An unknown sensor, an empty name or another suffix.
        """
        base = str(text).removesuffix(CAUSAL)
        try:
            return cls(tuple(base.split("_")), base != str(text))
        except ConfigError:
            raise ConfigError(f"model name {text!r}: not <sensor>[_<sensor>...][{CAUSAL}] "
                              f"with sensors among {', '.join(SENSORS)}") from None

    @classmethod
    def try_parse(cls, text: str) -> ModelName | None:
        """The model a text names, or None where it names none (a table's other columns)."""
        try:
            return cls.parse(text)
        except ConfigError:
            return None

    def __str__(self) -> str:
        return "_".join(self.sensors) + (CAUSAL if self.causal else "")

    def uses(self, sensor: str) -> bool:
        """Whether the model fuses ``sensor``."""
        return sensor in self.sensors

    @property
    def absolute(self) -> bool:
        """A model with GPS is absolute (its own world position); the others are relative,
        anchored at the first pose."""
        return self.uses("gps")

    @property
    def fused(self) -> bool:
        """More than one sensor (``imu_gps``), or the IMU with the vehicle speed."""
        return len(self.sensors) > 1

    def causal_track(self) -> ModelName:
        """The name of this model's causal track."""
        return replace(self, causal=True)

    def estimator_output(self) -> ModelName:
        """The name of the estimator's output this track belongs to (``causal`` False)."""
        return replace(self, causal=False)
