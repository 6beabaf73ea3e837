"""Frozen, validated data types with stacked arrays (no I/O).

Frame names are part of every type: a :class:`Trajectory` knows that it holds
``T_<world>_<body>``. Units are in the field names.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from odofuse.errors import OdofuseError

__all__ = ["Trajectory", "ImuSamples", "GpsFixes", "SpeedSamples", "StereoCalib"]


def _f64(a: object, shape_tail: tuple[int, ...], name: str) -> np.ndarray:
    arr = np.array(a, dtype=float)  # copy, so callers cannot mutate our data
    if arr.ndim != 1 + len(shape_tail) or arr.shape[1:] != shape_tail:
        raise OdofuseError(f"{name}: expected shape (N, {', '.join(map(str, shape_tail))})"
                           f" but got {arr.shape}")
    arr.setflags(write=False)
    return arr


def _check_time(t_s: np.ndarray, name: str, n: int) -> None:
    if len(t_s) != n:
        raise OdofuseError(f"{name}: {len(t_s)} timestamps but {n} samples")
    if not np.all(np.isfinite(t_s)):
        raise OdofuseError(f"{name}: non-finite timestamps")
    if n > 1 and np.any(np.diff(t_s) <= 0):
        i = int(np.argmax(np.diff(t_s) <= 0))
        raise OdofuseError(f"{name}: timestamps not strictly increasing at sample {i + 1}")


@dataclass(frozen=True)
class Trajectory:
    """Timed poses ``T_world_body`` of frame ``body`` in frame ``world``.

    Attributes
    ----------
    t_s : (N,) timestamps in seconds, strictly increasing.
    T_world_body : (N, 4, 4) poses.
    world, body : frame names, e.g. ``"cam0_first"`` and ``"cam0"``.
    """

    t_s: np.ndarray
    T_world_body: np.ndarray
    world: str = "world"
    body: str = "body"

    def __post_init__(self) -> None:
        T = np.array(self.T_world_body, dtype=float)
        if T.ndim != 3 or T.shape[1:] != (4, 4):
            raise OdofuseError(f"Trajectory: T_world_body must be (N, 4, 4), got {T.shape}")
        if not np.all(np.isfinite(T)):
            raise OdofuseError("Trajectory: non-finite pose values")
        T.setflags(write=False)
        object.__setattr__(self, "T_world_body", T)
        t = _f64(self.t_s, (), "Trajectory.t_s")
        _check_time(t, "Trajectory", len(T))
        object.__setattr__(self, "t_s", t)

    def __len__(self) -> int:
        return len(self.t_s)

    @property
    def p_world_m(self) -> np.ndarray:
        """(N, 3) positions of ``body`` in ``world`` (m)."""
        return self.T_world_body[:, :3, 3]

    @property
    def R_world_body(self) -> np.ndarray:
        """(N, 3, 3) orientations."""
        return self.T_world_body[:, :3, :3]

    def path_length_m(self) -> float:
        """Sum of distances between consecutive positions (m)."""
        return float(np.linalg.norm(np.diff(self.p_world_m, axis=0), axis=1).sum())

    def slice(self, idx: slice | np.ndarray) -> Trajectory:
        """A new trajectory with the poses selected by ``idx``."""
        return Trajectory(self.t_s[idx], self.T_world_body[idx], self.world, self.body)


@dataclass(frozen=True)
class ImuSamples:
    """IMU readings in the IMU frame (KITTI OXTS: x forward, y left, z up).

    Attributes
    ----------
    t_s : (N,) seconds. accel_mps2 : (N, 3) specific force. gyro_radps : (N, 3) angular rate.
    records_per_sample : how many logged IMU records each sample averages (1: each sample
        is one record). A reader that keeps the records between the frames
        (:func:`odofuse.data.loaders.frame_imu.frame_records`: ``dataset.step`` > 1, a bag's
        100 Hz IMU on a camera's clock) says how many; the joint filter's gyro end-sample
        weight is one record's (``fusion.joint.imu.gyro_end_weight``).
    """

    t_s: np.ndarray
    accel_mps2: np.ndarray
    gyro_radps: np.ndarray
    records_per_sample: int = 1

    def __post_init__(self) -> None:
        a = _f64(self.accel_mps2, (3,), "ImuSamples.accel_mps2")
        g = _f64(self.gyro_radps, (3,), "ImuSamples.gyro_radps")
        t = _f64(self.t_s, (), "ImuSamples.t_s")
        if len(a) != len(g):
            raise OdofuseError("ImuSamples: accel and gyro lengths differ")
        _check_time(t, "ImuSamples", len(a))
        if isinstance(self.records_per_sample, bool) or not isinstance(
                self.records_per_sample, int | np.integer) or self.records_per_sample < 1:
            raise OdofuseError("ImuSamples.records_per_sample: expected an integer >= 1, got "
                               f"{self.records_per_sample!r}")
        object.__setattr__(self, "records_per_sample", int(self.records_per_sample))
        for name, arr in (("accel_mps2", a), ("gyro_radps", g)):
            if not np.all(np.isfinite(arr)):
                raise OdofuseError(f"ImuSamples.{name}: non-finite values")
        object.__setattr__(self, "t_s", t)
        object.__setattr__(self, "accel_mps2", a)
        object.__setattr__(self, "gyro_radps", g)

    def __len__(self) -> int:
        return len(self.t_s)


@dataclass(frozen=True)
class GpsFixes:
    """GNSS fixes: geodetic ``lla`` and local ENU about the first fix (or a given origin).

    Attributes
    ----------
    t_s : (N,) seconds. lla_deg_deg_m : (N, 3) latitude, longitude (deg), altitude (m).
    p_enu_m : (N, 3) east, north, up (m).
    """

    t_s: np.ndarray
    lla_deg_deg_m: np.ndarray
    p_enu_m: np.ndarray
    cov_enu_m2: np.ndarray | None = None

    def __post_init__(self) -> None:
        t = _f64(self.t_s, (), "GpsFixes.t_s")
        lla = _f64(self.lla_deg_deg_m, (3,), "GpsFixes.lla_deg_deg_m")
        enu = _f64(self.p_enu_m, (3,), "GpsFixes.p_enu_m")
        if len(lla) != len(enu):
            raise OdofuseError("GpsFixes: lla and enu lengths differ")
        _check_time(t, "GpsFixes", len(lla))
        object.__setattr__(self, "t_s", t)
        object.__setattr__(self, "lla_deg_deg_m", lla)
        object.__setattr__(self, "p_enu_m", enu)
        if self.cov_enu_m2 is not None:
            cov = np.asarray(self.cov_enu_m2, dtype=np.float64)
            if cov.shape != (len(enu), 3, 3):
                raise OdofuseError(f"GpsFixes.cov_enu_m2: shape {cov.shape}, expected "
                                   f"({len(enu)}, 3, 3)")
            if not np.all(np.isfinite(cov)):
                raise OdofuseError("GpsFixes.cov_enu_m2: non-finite values")
            object.__setattr__(self, "cov_enu_m2", cov)

    def __len__(self) -> int:
        return len(self.t_s)

    def slice(self, idx: slice | np.ndarray) -> GpsFixes:
        """New fixes with those selected by ``idx`` (a slice, indices or a bool mask)."""
        cov = None if self.cov_enu_m2 is None else self.cov_enu_m2[idx]
        return GpsFixes(self.t_s[idx], self.lla_deg_deg_m[idx], self.p_enu_m[idx], cov)


@dataclass(frozen=True)
class SpeedSamples:
    """Forward speed of the vehicle (wheel odometry, CAN bus), the car's x axis.

    Attributes
    ----------
    t_s : (N,) seconds. speed_mps : (N,) forward speed (m/s; negative when reversing).
    """

    t_s: np.ndarray
    speed_mps: np.ndarray

    def __post_init__(self) -> None:
        t = _f64(self.t_s, (), "SpeedSamples.t_s")
        v = _f64(self.speed_mps, (), "SpeedSamples.speed_mps")
        _check_time(t, "SpeedSamples", len(v))
        if not np.all(np.isfinite(v)):
            raise OdofuseError("SpeedSamples.speed_mps: non-finite values")
        object.__setattr__(self, "t_s", t)
        object.__setattr__(self, "speed_mps", v)

    def __len__(self) -> int:
        return len(self.t_s)


@dataclass(frozen=True)
class StereoCalib:
    """Rectified stereo calibration.

    Attributes
    ----------
    K : (3, 3) intrinsics of the rectified cam0 (pixels).
    baseline_m : distance cam0 -> cam1 along +x of cam0 (m), > 0.
    image_size_px : (width, height).
    T_cam0_imu : (4, 4) pose of the IMU in cam0, or None when unknown.
    """

    K: np.ndarray
    baseline_m: float
    image_size_px: tuple[int, int]
    T_cam0_imu: np.ndarray | None = field(default=None)

    def __post_init__(self) -> None:
        K = np.array(self.K, dtype=float)
        if K.shape != (3, 3) or not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0:
            raise OdofuseError(f"StereoCalib: K must be a finite (3, 3) with fx, fy > 0: {K}")
        K.setflags(write=False)
        object.__setattr__(self, "K", K)
        b = float(self.baseline_m)
        if not np.isfinite(b) or b <= 0:
            raise OdofuseError(f"StereoCalib: baseline_m must be > 0, got {b}")
        object.__setattr__(self, "baseline_m", b)
        w, h = (int(v) for v in self.image_size_px)
        object.__setattr__(self, "image_size_px", (w, h))
        if self.T_cam0_imu is not None:
            T = np.array(self.T_cam0_imu, dtype=float)
            if T.shape != (4, 4) or not np.all(np.isfinite(T)):
                raise OdofuseError(
                    f"StereoCalib: T_cam0_imu must be a finite (4, 4), got {T.shape}")
            T.setflags(write=False)
            object.__setattr__(self, "T_cam0_imu", T)

    @property
    def fx(self) -> float:
        return float(self.K[0, 0])
