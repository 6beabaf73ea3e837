"""Sensor models by name: the sensors a model fuses, and a run's fullest fused model.

No pandas or matplotlib here: the run tables a cached run prints import this.
"""

from __future__ import annotations

from collections.abc import Iterable

from odofuse.core.model_name import SENSORS, ModelName
from odofuse.fusion.models import fused_models

__all__ = ["FULLEST_FIRST", "SENSORS", "fullest_model", "sensors_of", "sensors_text"]

FULLEST_FIRST: tuple[str, ...] = ("vision_imu_gps_speed", "imu_gps_speed", "vision_imu_gps",
                                  "imu_gps", "vision_gps", "vision_imu", "gps",
                                  "vision", "imu")
"""Sensor models, fullest first: where no model fuses every sensor that ran, a job is ranked
by the first of these it has."""


def sensors_of(models: Iterable[str]) -> list[str]:
    """The sensors named by sensor models (``imu_gps.causal`` -> imu, gps), in the order
    vision, imu, gps, speed."""
    names = [n for n in map(ModelName.try_parse, map(str, models)) if n is not None]
    return [s for s in SENSORS if any(n.uses(s) for n in names)]


def sensors_text(sensors: Iterable[str]) -> str:
    """``imu + gps`` for a page title."""
    return " + ".join(sensors)


def fullest_model(models: Iterable[str]) -> str | None:
    """The fullest fused model among ``models`` (the estimator's output, not ``.causal``):
    the one fusing every sensor that ran, else the first of :data:`FULLEST_FIRST`
    present, else the first model; None for no model."""
    names = [str(m) for m in models
             if (n := ModelName.try_parse(str(m))) is None or not n.causal]
    fused = fused_models(sensors_of(names))
    if fused and str(fused[-1]) in names:
        return str(fused[-1])
    return next((m for m in FULLEST_FIRST if m in names), names[0] if names else None)
