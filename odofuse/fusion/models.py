"""Sensor models of a run: which fused estimates a sensor set makes."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import numpy as np

from odofuse.core.model_name import CAUSAL, SENSORS, ModelName
from odofuse.core.types import Trajectory

__all__ = ["CAUSAL", "SENSORS", "causal_track", "fused_models"]




def fused_models(sensors: Iterable[str]) -> list[ModelName]:
    """Fused sensor models of a run: the full set, and vision_imu inside vision_imu_gps.

    ``speed`` (the vehicle's forward speed) is fused by the joint filter with the IMU: it
    makes no model on its own (``imu_gps_speed``, ``vision_imu_gps_speed``)."""
    sensors = set(sensors)
    order = [s for s in SENSORS if s in sensors]
    models = []
    if {"vision", "imu", "gps"} <= set(order):
        models.append(ModelName(("vision", "imu")))
    if len([s for s in order if s != "speed"]) > 1 or {"imu", "speed"} <= set(order):
        models.append(ModelName(tuple(order)))
    return models


def causal_track(res: Any) -> tuple[Trajectory, np.ndarray] | None:
    """A fused result's causal track and its spread (m), or None where it has none.

    A smoothed result (``info["smoothed"]``: the joint filter's RTS pass) carries its
    forward track in ``info["T_level_imu_filtered"]``; a filter's output
    (``info["smoothed"]`` False: the EKF/UKF peers, the cascade's particle filters, the
    joint filter without smoother) is causal itself; a batch solution (GTSAM) has none.
    """
    info = res.info
    smoothed = info.get("smoothed")
    if smoothed is False:
        return res.trajectory, np.asarray(res.spread_m)
    if smoothed and info.get("T_level_imu_filtered") is not None:
        tr = res.trajectory
        spread = info.get("spread_filtered_m", np.full(len(tr), np.nan))
        return Trajectory(tr.t_s, np.asarray(info["T_level_imu_filtered"]), world=tr.world,
                          body=tr.body), np.asarray(spread)
    return None
