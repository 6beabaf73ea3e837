"""What the step modules share: random streams, frame codes, the output frame."""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from odofuse.core.faults import (
    FRAME_CODES,
)
from odofuse.core.frames import level_truth, register_truths, to_output_frame
from odofuse.core.types import Trajectory
from odofuse.data.sequence import Sequence

log = logging.getLogger("odofuse")


# Independent random streams per step, all derived from the config's ``seed``.
STREAM = {"gps": 11, "gps_faults": 12, "imu_faults": 21, "fusion": 31}


# Codes of ``VoTrack.fault_frames`` (uint8 per frame; core.faults.fault_record reads them).
FRAME_OK, FRAME_FAULT, FRAME_SKIPPED = FRAME_CODES["ok"], FRAME_CODES["fault"], \
    FRAME_CODES["skipped"]


def step_rng(seed: int, stream: str) -> np.random.Generator:
    return np.random.default_rng([int(seed), STREAM[stream]])


def filled_records(dataset: Sequence) -> np.ndarray:
    """(N,) bool: OXTS records the logger filled in (all False when unknown or no OXTS)."""
    if dataset.oxts is None:
        return np.zeros(len(dataset.t_s), bool)
    return dataset.oxts.filled_mask()


def truth_has_orientation(dataset: Sequence) -> bool:
    """Whether the dataset's truth has an orientation (``Sequence.truth_has_orientation``)."""
    return bool(getattr(dataset, "truth_has_orientation", True))


NO_ORIENTATION_TRUTH = "positions only: no orientation truth"
"""``metrics.json`` ``info.truth`` of a truth of positions only (a NavSatFix reference)."""


def level_truth_of(dataset: Sequence) -> Trajectory | None:
    if dataset.gps is None or dataset.oxts is None:
        return dataset.truth_level  # a truth without GPS (EuRoC), or None
    return level_truth(dataset.gps, dataset.oxts.rpy_rad)


def output_frame(dataset: Sequence) -> tuple[str, Any]:
    """The run's output frame and ``T_cam0first_level`` (:func:`register_truths`)."""
    T_cam0_imu = dataset.calib.T_cam0_imu if dataset.calib is not None else None
    return register_truths(level_truth_of(dataset), dataset.ground_truth, T_cam0_imu,
                           dataset.has_cameras, ~filled_records(dataset))


def to_output(traj: Trajectory, dataset: Sequence, frame: str, T_c0f_level: Any,
               absolute: bool) -> Trajectory:
    """A track in the run's output frame (:func:`to_output_frame`)."""
    T_cam0_imu = dataset.calib.T_cam0_imu if dataset.calib is not None else None
    return to_output_frame(traj, frame, T_cam0_imu, T_c0f_level, absolute)
