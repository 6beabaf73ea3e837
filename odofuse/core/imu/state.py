"""The navigation state at the first IMU sample, and the dead reckoning from it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from odofuse.core.geometry import make_T
from odofuse.core.imu.params import ImuParams
from odofuse.core.strapdown import integrate_imu
from odofuse.core.types import ImuSamples, Trajectory
from odofuse.errors import FusionError

__all__ = ["InitialState", "ImuBias", "integrate_from", "dead_reckon"]


@dataclass(frozen=True)
class ImuBias:
    """IMU biases known at the start of a drive, and what they were measured over.

    Attributes
    ----------
    accel_mps2 : (3,) accelerometer bias (IMU frame, m/s^2).
    gyro_radps : (3,) gyro bias (IMU frame, rad/s).
    rest_s : seconds of rest the biases were averaged over (``imu.bias=rest``); 0: not
        measured (zero biases, or biases given by the caller).
    accel_sigma_mps2, gyro_sigma_radps : std of each bias as measured (the largest per
        axis); 0: not measured.
    """

    accel_mps2: np.ndarray
    gyro_radps: np.ndarray
    rest_s: float = 0.0
    accel_sigma_mps2: float = 0.0
    gyro_sigma_radps: float = 0.0

    def __post_init__(self) -> None:
        for name in ("accel_mps2", "gyro_radps"):
            arr = np.array(getattr(self, name), dtype=float)
            if arr.shape != (3,) or not np.all(np.isfinite(arr)):
                raise FusionError(f"ImuBias.{name}: expected finite (3,), got {arr.shape}")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        for name in ("rest_s", "accel_sigma_mps2", "gyro_sigma_radps"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise FusionError(f"ImuBias.{name}: must be finite >= 0, got {value}")
            object.__setattr__(self, name, float(value))


@dataclass(frozen=True)
class InitialState:
    """Navigation state at the first IMU sample, and where it came from.

    Attributes
    ----------
    p_level_m : (3,) position of the IMU in the level frame (m).
    v_level_mps : (3,) velocity in the level frame (m/s).
    R_level_imu : (3, 3) attitude.
    source : ``"gps"``, ``"ground_truth"`` or ``"rest"`` (the stated source).
    detail : how each part was obtained (for the run's manifest).
    yaw_sigma_rad : std of the initial heading (rad) where the source estimated it (GPS
        course, in-motion alignment); None: not stated (an estimator uses its own prior).
    gps_used_s : seconds of GPS fixes, from the first sample, that the state was made from
        (the latest fix its course fits, alignment or position fit read; 0 for a source
        other than ``"gps"``). A model without GPS in its name uses no fix after it.
    rollpitch_sigma_rad : std of the initial roll and pitch (rad) where the state's maker
        states one (the visual-inertial alignment, ``odofuse.fusion.vo_alignment``); None:
        not stated (an estimator uses its own prior).
    """

    p_level_m: np.ndarray
    v_level_mps: np.ndarray
    R_level_imu: np.ndarray
    source: str
    detail: str = ""
    yaw_sigma_rad: float | None = None
    gps_used_s: float = 0.0
    rollpitch_sigma_rad: float | None = None

    def __post_init__(self) -> None:
        for name, shape in (("p_level_m", (3,)), ("v_level_mps", (3,)), ("R_level_imu", (3, 3))):
            arr = np.array(getattr(self, name), dtype=float)
            if arr.shape != shape or not np.all(np.isfinite(arr)):
                raise FusionError(f"InitialState.{name}: expected finite {shape}, got {arr.shape}")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        R = self.R_level_imu
        if not np.allclose(R.T @ R, np.eye(3), atol=1e-6) or np.linalg.det(R) < 0:
            raise FusionError("InitialState.R_level_imu is not a rotation matrix")
        if self.yaw_sigma_rad is not None:
            ys = float(self.yaw_sigma_rad)
            if not (np.isfinite(ys) and ys > 0):
                raise FusionError(f"InitialState.yaw_sigma_rad: must be finite > 0, got {ys}")
            object.__setattr__(self, "yaw_sigma_rad", ys)
        if self.rollpitch_sigma_rad is not None:
            rp = float(self.rollpitch_sigma_rad)
            if not (np.isfinite(rp) and rp > 0):
                raise FusionError(f"InitialState.rollpitch_sigma_rad: must be finite > 0, got {rp}")
            object.__setattr__(self, "rollpitch_sigma_rad", rp)


def integrate_from(
    imu: ImuSamples, init: InitialState, accel_bias_mps2: np.ndarray,
    gyro_bias_radps: np.ndarray, params: ImuParams,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``R_level_imu`` (N, 3, 3), ``v_level_mps`` (N, 3), ``p_level_m`` (N, 3) integrated from
    ``init`` with the biases removed (:func:`odofuse.core.strapdown.integrate_imu`)."""
    return integrate_imu(
        imu.t_s,
        imu.accel_mps2 - np.asarray(accel_bias_mps2, dtype=float),
        imu.gyro_radps - np.asarray(gyro_bias_radps, dtype=float),
        init.R_level_imu, init.v_level_mps, init.p_level_m,
        params.gravity_mps2, params.integration, imu.records_per_sample,
    )


def dead_reckon(
    imu: ImuSamples,
    init: InitialState,
    accel_bias_mps2: np.ndarray,
    gyro_bias_radps: np.ndarray,
    params: ImuParams,
) -> Trajectory:
    """IMU-only track from ``init`` (equations: :mod:`odofuse.core.strapdown`).

    Parameters
    ----------
    imu : samples in the IMU frame. init : state at ``imu.t_s[0]``.
    accel_bias_mps2, gyro_bias_radps : (3,) biases subtracted from every sample.
    params : gravity and integration scheme.

    Returns
    -------
    ``Trajectory(imu.t_s, T_level_imu, world="level", body="imu")``.
    """
    R, _, p = integrate_from(imu, init, accel_bias_mps2, gyro_bias_radps, params)
    return Trajectory(imu.t_s, make_T(R, p), world="level", body="imu")
