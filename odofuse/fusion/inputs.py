"""What every estimator reads (:class:`FusionInputs`; it returns a
:class:`odofuse.fusion.result.FusionResult`).

Navigation frame: ``level`` = local ENU axes (x east, y north, z up) with its origin at the
dataset's first fix; body frame ``imu`` (x forward, y left, z up). Pure data, no I/O.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from odofuse.core.gnss_fixes import known_covariance
from odofuse.core.imu.state import ImuBias
from odofuse.core.timing import associate
from odofuse.core.types import GpsFixes, ImuSamples, SpeedSamples, Trajectory
from odofuse.errors import FusionError
from odofuse.fusion.vo_frames import vo_cov_in_imu, vo_in_imu, vo_noise_imu

if TYPE_CHECKING:
    from odofuse.core.imu import InitialState
    from odofuse.core.sigma import SensorSigma

__all__ = ["SigmaLike", "InitLike", "FusionInputs", "align_gps", "align_gps_cov",
           "align_speed", "gapfilled_imu_samples"]


@runtime_checkable
class SigmaLike(Protocol):
    """What fusion needs of ``odofuse.core.sigma.SensorSigma``.

    ``position_m`` : std of the sensor's position error (m), per axis.
    ``orientation_rad`` : std of its orientation error (rad), or NaN/None when it has none.
    """

    position_m: float
    orientation_rad: float | None


@runtime_checkable
class InitLike(Protocol):
    """What fusion needs of ``odofuse.core.imu.InitialState`` (all in the level frame)."""

    p_level_m: np.ndarray
    v_level_mps: np.ndarray
    R_level_imu: np.ndarray


def _arr(a: object, shape: tuple[int | None, ...], name: str) -> np.ndarray:
    out = np.array(a, dtype=float)
    ok = out.ndim == len(shape) and all(s is None or s == d for s, d in zip(shape, out.shape))
    if not ok:
        raise FusionError(f"FusionInputs.{name}: expected shape {shape}, got {out.shape}")
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class FusionInputs:
    """Synchronised estimator inputs, one entry per frame.

    Attributes
    ----------
    t_s : (N,) frame times (s), strictly increasing.
    imu : IMU samples at the same ``t_s`` (IMU frame, accel with gravity), or None.
    imu_track : IMU dead reckoning ``T_level_imu`` at ``t_s``, or None.
    vo_T_prev_curr : (N-1, 4, 4) relative poses of cam0 between frames, or None.
    vo_failed : (N-1,) bool, True where the VO pair failed (its pose is then ignored).
    T_cam0_imu : (4, 4) pose of the IMU in cam0; needed with VO.
    gps : noisy fixes (``p_enu_m`` in the level frame), possibly with gaps, or None.
    sigmas : ``{"vision" | "imu" | "gps": SensorSigma}``.
    init : initial state (from the first GPS fixes / accelerometer, never ground truth).
    imu_filled : (N,) bool, IMU samples of records the logger filled in (no measurement), or
        None (then only :func:`gapfilled_imu_samples` finds such samples).
    speed : forward speed of the vehicle (wheel speed, CAN bus; the time origin of
        ``t_s``), or None.
    vo_cov_prev_curr : (N-1, 6, 6) covariance of each VO step's ``[dt (m), phi (rad)]`` in
        cam0 axes (``odofuse.vision.vo.VoResult.cov_prev_curr``; NaN where unknown), or None.
    imu_bias : the IMU biases the dead reckoning subtracted (``imu.bias=rest``: measured over
        the drive's initial rest), the estimators' initial biases; None: zero.
    init_causal : the initial state the causal track of a model that fuses GPS starts from
        (the joint filter's forward pass, :func:`odofuse.fusion.joint.run_joint`): one made
        from the first ``imu.align_window_s`` of the fixes after the first that shows a
        course (decision 0033), where :attr:`init` saw more of them; None: :attr:`init`.
    """

    t_s: np.ndarray
    init: InitialState
    sigmas: Mapping[str, SensorSigma] = field(default_factory=dict)
    imu: ImuSamples | None = None
    imu_track: Trajectory | None = None
    vo_T_prev_curr: np.ndarray | None = None
    vo_failed: np.ndarray | None = None
    T_cam0_imu: np.ndarray | None = None
    gps: GpsFixes | None = None
    imu_filled: np.ndarray | None = None
    speed: SpeedSamples | None = None
    vo_cov_prev_curr: np.ndarray | None = None
    imu_bias: ImuBias | None = None
    init_causal: InitialState | None = None

    def __post_init__(self) -> None:
        t = _arr(self.t_s, (None,), "t_s")
        if len(t) < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
            raise FusionError("FusionInputs.t_s: need >= 2 finite, strictly increasing times")
        object.__setattr__(self, "t_s", t)
        n = len(t)
        if self.imu is not None and len(self.imu) != n:
            raise FusionError(f"FusionInputs.imu: {len(self.imu)} samples for {n} frames")
        if self.imu_filled is not None:
            filled = np.array(self.imu_filled, dtype=bool)
            if filled.shape != (n,):
                raise FusionError(f"FusionInputs.imu_filled: expected ({n},), got {filled.shape}")
            filled.setflags(write=False)
            object.__setattr__(self, "imu_filled", filled)
        if self.imu_track is not None and len(self.imu_track) != n:
            raise FusionError(f"FusionInputs.imu_track: {len(self.imu_track)} poses for {n} frames")
        if self.vo_T_prev_curr is not None:
            vo = _arr(self.vo_T_prev_curr, (n - 1, 4, 4), "vo_T_prev_curr")
            object.__setattr__(self, "vo_T_prev_curr", vo)
            failed = np.zeros(n - 1, bool) if self.vo_failed is None else np.array(
                self.vo_failed, dtype=bool)
            if failed.shape != (n - 1,):
                raise FusionError(f"FusionInputs.vo_failed: expected ({n - 1},), got "
                                  f"{failed.shape}")
            failed = failed | ~np.all(np.isfinite(vo.reshape(n - 1, -1)), axis=1)
            failed.setflags(write=False)
            object.__setattr__(self, "vo_failed", failed)
            if self.T_cam0_imu is None:
                raise FusionError("FusionInputs: vo_T_prev_curr given without T_cam0_imu")
            if self.vo_cov_prev_curr is not None:
                object.__setattr__(self, "vo_cov_prev_curr", _arr(
                    self.vo_cov_prev_curr, (n - 1, 6, 6), "vo_cov_prev_curr"))
        if self.T_cam0_imu is not None:
            object.__setattr__(self, "T_cam0_imu", _arr(self.T_cam0_imu, (4, 4), "T_cam0_imu"))
        for key in self.sigmas:
            if key not in ("vision", "imu", "gps"):
                raise FusionError(f"FusionInputs.sigmas: unknown key {key!r} "
                                  "(expected 'vision', 'imu', 'gps')")
        for field_name, init in (("init", self.init), ("init_causal", self.init_causal)):
            for name in ("p_level_m", "v_level_mps", "R_level_imu"):
                if init is not None and not hasattr(init, name):
                    raise FusionError(f"FusionInputs.{field_name}: missing attribute {name!r}")

    @property
    def n(self) -> int:
        """Number of frames."""
        return len(self.t_s)

    def available(self) -> frozenset[str]:
        """Sensors present in these inputs (``"imu"``, ``"vision"``, ``"gps"``,
        ``"speed"``)."""
        have = set()
        if self.imu is not None or self.imu_track is not None:
            have.add("imu")
        if self.vo_T_prev_curr is not None:
            have.add("vision")
        if self.gps is not None and len(self.gps) > 0:
            have.add("gps")
        if self.speed is not None and len(self.speed) > 0:
            have.add("speed")
        return frozenset(have)

    def sigma(self, sensor: str) -> Any:
        """The :class:`SensorSigma` of ``sensor``; :class:`FusionError` naming the key if absent."""
        if sensor not in self.sigmas:
            raise FusionError(f"FusionInputs.sigmas: no entry for {sensor!r} "
                              f"(have {sorted(self.sigmas)})")
        return self.sigmas[sensor]

    def vo_T_imuprev_imucurr(self) -> np.ndarray:
        """(N-1, 4, 4) VO motion of the IMU: ``inv(T_cam0_imu) @ T_prev_curr @ T_cam0_imu``."""
        if self.vo_T_prev_curr is None or self.T_cam0_imu is None:
            raise FusionError("FusionInputs: no visual odometry")
        return vo_in_imu(self.vo_T_prev_curr, self.T_cam0_imu)

    def vo_noise_imu(self) -> np.ndarray:
        """(6, 6) covariance of one VO step in the IMU frame (:meth:`vo_T_imuprev_imucurr`).

        ``[translation (m), rotation error (rad)]``. Translation: the vision sigma's
        per-axis stds (``position_axes_m``, cam0 axes) turned into the IMU frame,
        ``C_imu = R^T diag(s^2) R`` with ``R`` the rotation of ``T_cam0_imu`` (isotropic
        ``position_m`` when not given). Rotation: isotropic ``orientation_rad``. Per-axis
        rotation stds were tried and not kept: VO's rotation error is a drift (its per-axis
        std leaves the mean out), and a tighter yaw sigma hands VO's heading drift to the
        filter (drive 2011_09_26_drive_0039 KITTI t_err 0.72 -> 0.81 %; docs/joint_filter.md).
        """
        if self.T_cam0_imu is None:
            raise FusionError("FusionInputs: no visual odometry")
        return vo_noise_imu(self.sigma("vision"), self.T_cam0_imu)

    def vo_noise_imu_per_frame(self) -> np.ndarray:
        """(N-1, 6, 6) covariance of each VO step in the IMU frame (:func:`vo_cov_in_imu` of
        :attr:`vo_cov_prev_curr`; NaN where the VO gave none)."""
        if self.vo_T_prev_curr is None or self.T_cam0_imu is None:
            raise FusionError("FusionInputs: no visual odometry")
        if self.vo_cov_prev_curr is None:
            raise FusionError("FusionInputs.vo_cov_prev_curr: the VO track has no per-frame "
                              "covariance (fusion.joint.vo.noise=per_frame needs one; "
                              "recompute the vo step)")
        return vo_cov_in_imu(self.vo_cov_prev_curr, self.vo_T_prev_curr, self.T_cam0_imu)

    def T_level_imu0(self) -> np.ndarray:
        """(4, 4) initial pose from :attr:`init`."""
        T = np.eye(4)
        T[:3, :3] = np.asarray(self.init.R_level_imu, float)
        T[:3, 3] = np.asarray(self.init.p_level_m, float)
        return T


def align_gps(t_s: np.ndarray, gps: GpsFixes | None, tol_s: float | None = None) -> np.ndarray:
    """GPS positions on the frame clock: (N, 3) ``p_level_m``, NaN rows where no fix.

    A fix is assigned to the nearest frame when within ``tol_s`` (default: half the median
    frame interval), by :func:`odofuse.core.timing.associate` (one fix per frame).
    """
    if gps is None or len(gps) == 0:
        return np.full((len(t_s), 3), np.nan)
    return _on_frames(t_s, gps.t_s, gps.p_enu_m, tol_s)


def _on_frames(t_s: np.ndarray, t_src_s: np.ndarray, values: np.ndarray,
               tol_s: float | None) -> np.ndarray:
    """``values`` (M, ...) sampled at ``t_src_s`` put on the frame clock ``t_s`` (N, ...),
    NaN where no sample is within ``tol_s`` (default half the median frame interval) of a
    frame; one sample per frame (:func:`odofuse.core.timing.associate`)."""
    t_s = np.asarray(t_s, float)
    values = np.asarray(values, float)
    out = np.full((len(t_s), *values.shape[1:]), np.nan)
    tol = 0.5 * float(np.median(np.diff(t_s))) if tol_s is None else tol_s
    i_src, i_frame = associate(np.asarray(t_src_s, float), t_s, tol)
    out[i_frame] = values[i_src]
    return out


def align_gps_cov(t_s: np.ndarray, gps: GpsFixes | None,
                  tol_s: float | None = None) -> np.ndarray | None:
    """The fixes' stated ENU covariances on the frame clock (:func:`align_gps`): (N, 3, 3)
    m^2, NaN where no fix or where the fix states none (not positive definite: a receiver
    that does not know it states zeros); None when no fix states one."""
    if gps is None or gps.cov_enu_m2 is None:
        return None
    known = known_covariance(gps.cov_enu_m2)
    if not known.any():
        return None
    cov = np.where(known[:, None, None], gps.cov_enu_m2, np.nan)
    return _on_frames(t_s, gps.t_s, cov, tol_s)


def align_speed(t_s: np.ndarray, speed: SpeedSamples | None,
                tol_s: float | None = None) -> np.ndarray:
    """Forward speeds on the frame clock: (N,) m/s, NaN where no sample.

    Like :func:`align_gps`: a sample is assigned to the nearest frame when within ``tol_s``
    (default: half the median frame interval), one sample per frame.
    """
    if speed is None or len(speed) == 0:
        return np.full(len(t_s), np.nan)
    return _on_frames(t_s, speed.t_s, speed.speed_mps, tol_s)


def gapfilled_imu_samples(imu: ImuSamples, min_run: int = 3, tol: float = 1e-9) -> np.ndarray:
    """(N,) bool: IMU samples that are linear interpolations of their neighbours (gap fill).

    A logger that fills a gap of its inertial records by linear interpolation (KITTI raw
    OXTS, e.g. records 0-12 of 2011_09_30_drive_0020) leaves samples whose six channels
    all lie exactly on a line through their neighbours, with a slope: no real sensor noise
    does that, so such samples carry no measurement of the motion. Flagged: every sample
    of a run of at least ``min_run`` consecutive interior collinear samples, and the two
    end samples bounding that run. A run where every channel is constant (a noise-free
    simulated IMU at constant speed) is not flagged.

    Parameters
    ----------
    imu : samples (accel in m/s^2, gyro in rad/s, IMU frame). min_run : shortest run of
        interior collinear samples flagged. tol : absolute tolerance on the second
        (and, for flatness, first) differences, per sample, in the channels' units.
    """
    x = np.concatenate([np.asarray(imu.accel_mps2, float), np.asarray(imu.gyro_radps, float)],
                       axis=1)
    n = len(x)
    out = np.zeros(n, bool)
    if n < min_run + 2:
        return out
    scale = 1.0 + np.abs(x[1:-1])
    d2 = np.abs(x[2:] - 2.0 * x[1:-1] + x[:-2]) <= tol * scale
    sloped = np.any(np.abs(x[2:] - x[:-2]) > tol * scale, axis=1)
    interior = np.zeros(n, bool)
    interior[1:-1] = np.all(d2, axis=1) & sloped
    k = 0
    while k < n:
        if not interior[k]:
            k += 1
            continue
        j = k
        while j < n and interior[j]:
            j += 1
        if j - k >= min_run:
            out[k - 1:j + 1] = True
        k = j
    return out
