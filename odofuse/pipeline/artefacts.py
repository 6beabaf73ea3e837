"""Typed artefacts the pipeline steps hand each other (stored by ``odofuse.io.artefacts``)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from odofuse.core.imu import DeadReckoning, InitialState
from odofuse.core.types import GpsFixes, ImuSamples, Trajectory
from odofuse.vision.vo import VoResult

__all__ = ["VoTrack", "GpsTrack", "ImuTrack", "Calibration"]


@dataclass(frozen=True)
class VoTrack:
    """The ``vo`` step: per-pair results and the chained cam0 trajectory (cam0_first/cam0)."""

    result: VoResult
    trajectory: Trajectory
    fault_frames: np.ndarray


@dataclass(frozen=True)
class GpsTrack:
    """The ``gps`` step: the fixes used (level frame), the GPS-alone track, its sigma.

    ``sigma_enu_m``: the error model's sigma of simulated fixes, the sigma the recorded
    fixes state (their covariance, or ``gps.sigma_m``), or NaN where they state none.
    ``info``: ``simulate`` (bool), ``source`` (``"dataset"`` or ``"nmea"``),
    ``sigma_source`` (``"simulated"``, ``"covariance"``, ``"config"`` or ``"unknown"``),
    and for an NMEA log its path and counts.
    """

    fixes: GpsFixes
    trajectory: Trajectory
    sigma_enu_m: np.ndarray
    jumped: np.ndarray
    detail: str = ""
    info: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class ImuTrack:
    """The ``imu`` step: the IMU samples used (faults applied) and the dead reckoning.

    ``dead_reckoning`` is IMU alone's, from an initial state that saw the first
    ``imu.align_window_s`` of the fixes; ``dead_reckoning_gps`` the one the models that fuse
    GPS start from (every fix; None: the same). ``filled``: (N,) bool, samples of records
    the logger filled in (held at the nearest real reading in ``samples``; estimators treat
    them as no measurement), or None. ``init_causal``: the initial state the causal track of
    a model with GPS starts from, made from the first ``imu.align_window_s`` of the fixes
    after the first that shows a course (``odofuse.core.imu.causal_start_fixes``, decision
    0033); None: ``dead_reckoning``'s (the drive moves from its first fix on).
    """

    samples: ImuSamples
    dead_reckoning: DeadReckoning
    filled: np.ndarray | None = None
    dead_reckoning_gps: DeadReckoning | None = None
    init_causal: InitialState | None = None

    def for_model(self, fuses_gps: bool) -> DeadReckoning:
        """The dead reckoning a model starts from: ``dead_reckoning_gps`` where it fuses GPS
        (and there is one), else ``dead_reckoning``."""
        if fuses_gps and self.dead_reckoning_gps is not None:
            return self.dead_reckoning_gps
        return self.dead_reckoning


@dataclass(frozen=True)
class Calibration:
    """The ``calibration`` step: a sigma per sensor and what it was calibrated on."""

    sigmas: dict[str, Any]
    source: str
    sequences: tuple[str, ...]
    leakage: bool
    detail: dict[str, Any] = field(default_factory=dict)
