"""Configs of other drives, for the DAG's declared variant inputs.

``calibration.sequences`` names drives to calibrate the sigmas on (no ground-truth
leakage); ``pipelines/odometry.yaml`` declares them as the calibration step's ``others``
input, and the runner runs the upstream steps on each drive's config made here.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

from odofuse.errors import ConfigError

__all__ = ["variant_config"]


def variant_config(plain: Mapping[str, Any], name: str) -> dict[str, Any]:
    """The config of another drive of the same dataset kind (for calibration)."""
    variant = copy.deepcopy(dict(plain))
    nmea = (variant.get("gps") or {}).get("nmea_path")
    if nmea:
        raise ConfigError(f"calibration.sequences={list(plain['calibration']['sequences'])}: "
                          f"gps.nmea_path={nmea} is the scored drive's receiver log, not "
                          f"drive {name!r}'s; calibrate on the drive itself "
                          "(calibration=same_sequence) or use sigma=manufacturer")
    ds = variant["dataset"]
    kind = ds["name"]
    if kind == "synthetic":
        try:
            # "+N": the seed N after the scored drive's (calibration=other_seed)
            ds["seed"] = int(ds["seed"]) + int(name) if name.startswith("+") else int(name)
        except ValueError as exc:
            raise ConfigError(f"calibration.sequences: synthetic drives are named by seed "
                              f"or by '+N' (N seeds on), got {name!r}") from exc
    elif kind == "kitti_odometry":
        ds["sequence"] = name
    elif kind == "kitti_raw":
        date, _, drive = name.rpartition("/")
        ds["drive"] = drive
        ds["date"] = date or ds["date"]
    ds["first"], ds["last"], ds["step"] = 0, None, 1
    variant["calibration"] = {"sequences": []}
    return variant
