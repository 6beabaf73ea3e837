"""The lines a run's report adds above its tables on what its figures used: sigmas measured
on the scored drive's own truth, and initial states whose fixes cover the whole drive."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from odofuse.core.model_name import ModelName

__all__ = ["causal_start_note", "init_gps_note", "leakage_note"]

WHOLE_DRIVE = 0.9
"""A window of fixes at least this share of the drive counts as the whole drive."""


def leakage_note(calibration: Mapping[str, Any] | None) -> str | None:
    """A line where the sensor sigmas were measured against the scored drive's own ground
    truth (``calibration.leakage``: the thesis's practice, ``sigma=ground_truth`` with
    ``calibration=same_sequence``)."""
    if not calibration or not calibration.get("leakage"):
        return None
    return ("sigmas measured against this drive's own ground truth (calibration.leakage: "
            "true; sigma=manufacturer or calibration.sequences=[...] uses none of it)")


def init_gps_note(imu_init: Mapping[str, Any] | None,
                  models: Mapping[str, Mapping[str, float]]) -> str | None:
    """A line for the report where the models without GPS had the fixes of (nearly) the
    whole drive for their initial state: the drive is not longer than the initial state's
    window (``imu.align_window_s``, the heading's course fits), so "IMU alone" is not."""
    if not imu_init or "gps_used_s" not in imu_init:
        return None
    used, drive = float(imu_init["gps_used_s"]), float(imu_init.get("drive_s", 0.0))
    names = {m: ModelName.try_parse(m) for m in models}
    without = [m for m, n in names.items() if n is not None and n.uses("imu")
               and not n.uses("gps")]
    if not without or drive <= 0 or used < WHOLE_DRIVE * drive:
        return None
    return (f"the IMU's initial state used {used:.1f} s of GPS fixes of this {drive:.1f} s "
            f"drive: {', '.join(without)} had the fixes of the whole drive (the drive is "
            "not longer than the initial state's windows: imu.align_window_s and the "
            "heading's course fits)")


def causal_start_note(imu_init: Mapping[str, Any] | None,
                      models: Mapping[str, Mapping[str, float]]) -> str | None:
    """A line for the report where the causal track of a model with GPS started from the
    fixes of (nearly) the whole drive (``models.<m>.init_state_gps_s``, decision 0033: the
    first ``imu.align_window_s`` after the first fix that shows a course): that track is
    then no more causal than the smoothed one."""
    drive = float((imu_init or {}).get("drive_s", 0.0))
    if drive <= 0:
        return None
    whole = [m for m, figures in models.items()
             if figures.get("init_state_gps_s", 0.0) >= WHOLE_DRIVE * drive]
    if not whole:
        return None
    used = max(float(models[m]["init_state_gps_s"]) for m in whole)
    return (f"{', '.join(whole)} started from {used:.1f} s of GPS fixes of this {drive:.1f} s "
            "drive: the fixes of the whole drive (their start takes imu.align_window_s "
            "after the first fix that shows a course)")
