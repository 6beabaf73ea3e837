"""Sensor models of a run: which fused estimates a sensor set makes."""

from __future__ import annotations

from collections.abc import Iterable

__all__ = ["fused_models"]


def fused_models(sensors: Iterable[str]) -> list[str]:
    """Fused sensor models of a run: the full set, and vision_imu inside vision_imu_gps."""
    sensors = set(sensors)
    order = [s for s in ("vision", "imu", "gps") if s in sensors]
    models = []
    if {"vision", "imu", "gps"} <= set(order):
        models.append("vision_imu")
    if len(order) > 1:
        models.append("_".join(order))
    return models
