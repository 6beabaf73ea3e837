"""Sensor standard deviations for the filters (thesis 3.4, 4.3, 5.1-5.2, Tables 4-5).

Pure numpy/scipy: no files, no OpenCV, no Hydra.

Two sources (``SensorSigma.source``):

``"ground_truth"`` -- run the sensor alone, compare with ground truth, take the standard
deviation of the error (:func:`sigma_from_ground_truth`, pooled over several calibration
drives by :func:`calibrate`, so that the drive evaluated is never the one calibrated on).

* ``kind="relative"`` (visual odometry, IMU dead reckoning): the error of each per-step
  increment. With ``dT = inv(T_k) T_{k+1}`` for the estimate and the ground truth, the
  position error is ``t(dT_est) - t(dT_gt)`` (each increment in the body frame of its own
  previous pose), the orientation error the rotation vector ``log(R(dT_gt)^T R(dT_est))``.
* ``kind="absolute"`` (GPS): the error ``p_est - p_gt`` of each position in the world frame.

In both cases the figure is *pooled per axis*: the per-axis spreads are combined as
``sqrt(mean(var_x, var_y, var_z))``, i.e. the sigma of one axis of an isotropic Gaussian,
which is what a filter's diagonal noise needs. Each axis's spread is taken about zero by
default (``about="zero"``: the RMS of the error, ``ddof=0``), so a sensor's systematic error
(VO's heading drift a frame, an IMU's bias) counts as error: a filter that models the sensor
as white noise is told how far it is off, not how steady its offset is. ``about="mean"`` is
the thesis's standard deviation (about each axis's mean, ``ddof=1``), which leaves the mean
out (:data:`ABOUT`). A GPS's figure pools east and north only (:data:`DEFAULT_AXES`): like
``gps.sigma_m`` and the estimated sigma it is the per-axis *horizontal* sigma, the filters
scale the vertical one by their ``vertical_factor``, and a fix's vertical error (about 1.5x
its horizontal one) pooled in would make every axis's sigma 19 % too large. The per-axis
values and means (the part a std leaves out) are in ``detail``. For small angles the
rotation-vector components are the roll/pitch/yaw increment errors, so the orientation sigma
compares with the thesis's Euler-angle figures (thesis: vision 0.0427, IMU 0.012435).

A relative sensor's increments can be taken over a horizon instead of one step
(``horizon_s``: the increment from each pose to the one ``k`` steps later, its error divided
by ``sqrt(k)``). A white per-step error gives the same sigma at every horizon; an error
with a steady part (VO's heading drift, its scale) grows faster than ``sqrt(k)``, and the
figure over the horizon is the white noise whose random walk has the sensor's error at the
horizon: what a filter that takes the sensor for white noise must be told for its
integrated motion to be judged right (decision 0030).

``"manufacturer"`` -- a datasheet figure (:mod:`odofuse.core.sigma_datasheet`).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from odofuse.core.geometry import interpolate_poses, relative_T, so3_log
from odofuse.core.timing import associate
from odofuse.core.types import Trajectory
from odofuse.errors import ConfigError, FusionError

__all__ = [
    "SensorSigma",
    "ABOUT",
    "check_about",
    "check_horizon_s",
    "match_times",
    "tracks_vs_truth",
    "calibrate_on_drives",
    "step_errors",
    "horizon_steps",
    "sigma_from_ground_truth",
    "calibrate",
]

_SOURCES = ("ground_truth", "manufacturer", "estimated")
_KINDS = ("relative", "absolute")
ABOUT = ("zero", "mean")
"""What a ground-truth sigma's spread is taken about: ``"zero"`` (RMS) or ``"mean"`` (std)."""
DEFAULT_AXES: dict[str, tuple[int, ...]] = {"relative": (0, 1, 2), "absolute": (0, 1)}
"""The position axes pooled by default, per kind: a GPS's sigma is the horizontal one."""


@dataclass(frozen=True)
class SensorSigma:
    """Standard deviation of a sensor's error, and where it came from.

    Attributes
    ----------
    position_m : per-axis position sigma (m): per step for relative sensors, per fix for
        absolute ones.
    orientation_rad : per-axis orientation sigma (rad, per step), or ``None``.
    source : ``"ground_truth"``, ``"manufacturer"`` (a stated figure: a datasheet, the
        config, a receiver's covariance) or ``"estimated"`` (from the filter's innovations,
        :mod:`odofuse.fusion.gps_sigma`).
    detail : how it was obtained (kind, drives, per-axis values, datasheet figure).
    position_axes_m : (3,) the position spread of each axis (m, as ``position_m``), in the
        sensor's own body frame for a relative sensor (vision: cam0 x right, y down, z
        forward), where it was measured (ground truth, three axes); None otherwise.
        ``position_m`` is their RMS.
        Stereo VO is far from isotropic (drive 2011_09_26_drive_0039: [0.008, 0.016, 0.040]
        m per frame, the depth axis worst), so a filter that weighs VO against the IMU uses
        them where given.
    moment : (6, 6) second moment ``E[e e^T]`` of a relative sensor's step error ``e = [dp
        (m, the previous body frame), phi (rad)]`` (``about="zero"``; its covariance about
        the mean with ``about="mean"``), where it was measured with orientation and three
        axes; None otherwise. Its cross terms say how the errors go together: VO trades a
        yaw error for a lateral one (``docs/joint_filter.md``).
    """

    position_m: float
    orientation_rad: float | None
    source: str
    detail: str = ""
    position_axes_m: tuple[float, float, float] | None = None
    moment: tuple[tuple[float, ...], ...] | None = None

    def __post_init__(self) -> None:
        if self.source not in _SOURCES:
            raise ConfigError(
                f"sigma.source: unknown value {self.source!r}; allowed: {', '.join(_SOURCES)}"
            )
        values = [("position_m", self.position_m)]
        if self.orientation_rad is not None:
            values.append(("orientation_rad", self.orientation_rad))
        for name, value in values:
            if not np.isfinite(value) or value < 0:
                raise FusionError(f"SensorSigma.{name}: must be finite and >= 0, got {value}")
            object.__setattr__(self, name, float(value))
        if self.position_axes_m is not None:
            arr = np.asarray(self.position_axes_m, dtype=float)
            if arr.shape != (3,) or not np.all(np.isfinite(arr)) or np.any(arr < 0):
                raise FusionError("SensorSigma.position_axes_m: expected 3 finite values >= 0, "
                                  f"got {self.position_axes_m}")
            object.__setattr__(self, "position_axes_m", tuple(float(a) for a in arr))
        if self.moment is not None:
            M = np.asarray(self.moment, dtype=float)
            if (M.shape != (6, 6) or not np.all(np.isfinite(M))
                    or not np.allclose(M, M.T, atol=1e-12 + 1e-9 * np.abs(M).max())):
                raise FusionError("SensorSigma.moment: expected a finite symmetric (6, 6) "
                                  f"matrix, got shape {M.shape}")
            object.__setattr__(self, "moment", tuple(tuple(float(x) for x in r) for r in M))


def _check_pair(est: Trajectory, gt: Trajectory, tol_s: float) -> None:
    if (est.world, est.body) != (gt.world, gt.body):
        raise FusionError(
            f"sigma: estimate is T_{est.world}_{est.body} but ground truth is "
            f"T_{gt.world}_{gt.body}; express both in the same frames"
        )
    if len(est) != len(gt) or not np.allclose(est.t_s, gt.t_s, rtol=0.0, atol=tol_s):
        raise FusionError(
            f"sigma: estimate ({len(est)} poses) and ground truth ({len(gt)} poses) do not "
            "share timestamps; use match_times first"
        )


def match_times(
    est: Trajectory, gt: Trajectory, tol_s: float = 1e-3
) -> tuple[Trajectory, Trajectory]:
    """Restrict both tracks to the timestamps they share (within ``tol_s``).

    Useful for GPS tracks with outages (pairs by :func:`odofuse.core.timing.associate`).
    Returns ``(est_sub, gt_sub)`` with ``gt_sub.t_s`` replaced by ``est_sub.t_s`` so that
    they compare equal.
    """
    if len(gt) < 2 or len(est) < 2:
        raise FusionError("sigma: each track needs at least two poses")
    i, j = associate(est.t_s, gt.t_s, tol_s)
    if len(i) < 2:
        raise FusionError("sigma: fewer than two common timestamps between the tracks")
    gt_sub = Trajectory(est.t_s[i], gt.T_world_body[j], gt.world, gt.body)
    return est.slice(i), gt_sub


def horizon_steps(t_s: np.ndarray, horizon_s: float) -> int:
    """The number of steps of a track with timestamps ``t_s`` (s, (N,)) that lasts
    ``horizon_s`` (s, >= 0): ``round(horizon_s / median step)``, at least 1 and at most
    ``N - 2`` (so that two increments are left); 1 for ``horizon_s`` 0."""
    check_horizon_s(horizon_s)
    t = np.asarray(t_s, dtype=float)
    if horizon_s == 0 or len(t) < 4:
        return 1
    dt = float(np.median(np.diff(t)))
    k = int(round(horizon_s / dt)) if dt > 0 else 1
    return max(1, min(k, len(t) - 2))


def step_errors(
    est: Trajectory, gt: Trajectory, kind: str, tol_s: float = 1e-6, steps: int = 1,
) -> tuple[np.ndarray, np.ndarray]:
    """Errors whose std is the sigma (module docstring).

    ``steps`` (relative sensors, >= 1): the increments are taken over that many steps, every
    start pose in turn, and their errors divided by ``sqrt(steps)``: the per-step error of a
    white noise that grows as the sensor's error does over ``steps`` steps.

    Returns
    -------
    position_err_m : (M, 3); ``M = N - steps`` for ``relative``, ``N`` for ``absolute``.
    orientation_err_rad : (M, 3) rotation vectors of the error.
    """
    if kind not in _KINDS:
        raise ConfigError(f"sigma.kind: unknown value {kind!r}; allowed: {', '.join(_KINDS)}")
    _check_pair(est, gt, tol_s)
    k = int(steps)
    if k < 1:
        raise FusionError(f"sigma: steps must be >= 1, got {steps}")
    if kind == "relative":
        if len(est) < k + 1:
            raise FusionError(f"sigma: a relative sensor over {k} steps needs at least {k + 1} "
                              f"poses, got {len(est)}")
        d_est, d_gt = relative_T(est.T_world_body, k), relative_T(gt.T_world_body, k)
    else:
        d_est, d_gt = est.T_world_body, gt.T_world_body
    e_p = d_est[:, :3, 3] - d_gt[:, :3, 3]
    e_r = so3_log(np.swapaxes(d_gt[:, :3, :3], -1, -2) @ d_est[:, :3, :3])
    if kind == "relative" and k > 1:
        e_p, e_r = e_p / np.sqrt(k), e_r / np.sqrt(k)
    return e_p, e_r


def _pooled(err: np.ndarray, about: str) -> tuple[float, np.ndarray, np.ndarray]:
    """(pooled sigma, per-axis spread, per-axis mean) of (M, D) errors: the spread about zero
    (RMS) or about the mean (std, ddof=1)."""
    if len(err) < 2:
        raise FusionError("sigma: fewer than two errors to take a standard deviation of")
    std = np.sqrt(np.mean(err**2, axis=0)) if about == "zero" else err.std(axis=0, ddof=1)
    return float(np.sqrt(np.mean(std**2))), std, err.mean(axis=0)


def check_horizon_s(horizon_s: Any) -> float:
    """``horizon_s`` as a float if it is a finite number >= 0 (s), else a
    :class:`ConfigError` naming ``sigma.vision_horizon_s``."""
    try:
        value = float(horizon_s)
    except (TypeError, ValueError):
        value = float("nan")
    if isinstance(horizon_s, bool) or not (np.isfinite(value) and value >= 0):
        raise ConfigError(f"sigma.vision_horizon_s: must be a finite number of seconds >= 0, "
                          f"got {horizon_s!r}")
    return value


def check_about(about: str) -> str:
    """``about`` if it is one of :data:`ABOUT`, else a :class:`ConfigError` naming
    ``sigma.about``."""
    if about not in ABOUT:
        raise ConfigError(f"sigma.about: unknown value {about!r}; allowed: {', '.join(ABOUT)}")
    return about


def _sigma_from_errors(
    e_p: np.ndarray, e_r: np.ndarray | None, kind: str, what: str, about: str,
    steps_note: str = "",
) -> SensorSigma:
    spread = "RMS" if check_about(about) == "zero" else "std"
    pos, pos_std, pos_mean = _pooled(e_p, about)
    detail = (f"{kind} errors vs ground truth over {what}, {steps_note}{len(e_p)} samples; "
              f"per-axis position {spread} {np.round(pos_std, 5).tolist()} m, mean "
              f"{np.round(pos_mean, 5).tolist()} m")
    rot = None
    if e_r is not None:
        rot, rot_std, rot_mean = _pooled(e_r, about)
        detail += (f"; orientation {spread} {np.round(rot_std, 6).tolist()} rad, mean "
                   f"{np.round(rot_mean, 6).tolist()} rad")
    three = e_p.shape[1] == 3
    moment = None
    if three and e_r is not None:
        e = np.hstack([e_p, e_r])
        if about == "mean":
            e = e - e.mean(axis=0)
        moment = e.T @ e / (len(e) - (about == "mean"))
        moment = tuple(map(tuple, 0.5 * (moment + moment.T)))
    return SensorSigma(pos, rot, "ground_truth", detail,
                       position_axes_m=tuple(pos_std) if three else None, moment=moment)


def sigma_from_ground_truth(
    est: Trajectory,
    gt: Trajectory,
    kind: str,
    orientation: bool | None = None,
    axes: tuple[int, ...] | None = None,
    tol_s: float = 1e-6,
    about: str = "zero",
    horizon_s: float = 0.0,
) -> SensorSigma:
    """Thesis sigma: the spread of the error of a sensor run alone against ground truth.

    Parameters
    ----------
    est, gt : same ``world``/``body`` names and timestamps (else :class:`FusionError`).
    kind : ``"relative"`` (per-step increments: VO, IMU) or ``"absolute"`` (GPS).
    orientation : whether to compute an orientation sigma; default True for relative, False
        for absolute (a GPS does not measure attitude).
    axes : position axes pooled; None: :data:`DEFAULT_AXES` of ``kind`` (all three for a
        relative sensor, east and north for an absolute one).
    about : ``"zero"`` (RMS, default) or ``"mean"`` (the thesis's std; :data:`ABOUT`).
    horizon_s : a relative sensor's increments are taken over the steps that last this long
        (s; :func:`horizon_steps`, :func:`step_errors`), so that the sigma is the white noise
        whose random walk grows as the sensor's error does over the horizon; 0 (default):
        one step, the thesis's.

    Returns
    -------
    :class:`SensorSigma` with ``source="ground_truth"``.
    """
    k = horizon_steps(est.t_s, horizon_s) if kind == "relative" else 1
    e_p, e_r = step_errors(est, gt, kind, tol_s, steps=k)
    with_rot = kind == "relative" if orientation is None else orientation
    return _sigma_from_errors(e_p[:, list(_axes(kind, axes))], e_r if with_rot else None,
                              kind, f"{est.world}->{est.body}", about, _steps_note(k, horizon_s))


def _steps_note(k: int, horizon_s: float) -> str:
    """What ``detail`` says of increments over ``k`` steps (nothing for one step)."""
    return "" if k == 1 else f"increments over {k} steps ({horizon_s:g} s) / sqrt({k}), "


def _axes(kind: str, axes: tuple[int, ...] | None) -> tuple[int, ...]:
    """``axes``, or the default of ``kind`` (checked by :func:`step_errors`)."""
    return DEFAULT_AXES.get(kind, (0, 1, 2)) if axes is None else axes


def calibrate(
    pairs: Iterable[tuple[Trajectory, Trajectory]],
    kind: str,
    names: Iterable[str] | None = None,
    evaluated: str | None = None,
    orientation: bool | None = None,
    axes: tuple[int, ...] | None = None,
    about: str = "zero",
    horizon_s: float = 0.0,
) -> SensorSigma:
    """Sigma pooled over several ``(estimate, ground truth)`` pairs (calibration drives).

    The errors of all pairs are concatenated, then the std is taken (so a long drive weighs
    more than a short one).

    Parameters
    ----------
    pairs : ``(est, gt)`` tracks, one pair per calibration drive.
    names : the drives' names, recorded in ``detail``.
    evaluated : name of the drive the sigma will be used on; :class:`ConfigError` if it is
        among ``names`` (ground-truth leakage).
    about, horizon_s : as :func:`sigma_from_ground_truth` (the horizon's steps are counted on
        each pair's own timestamps).

    Returns
    -------
    :class:`SensorSigma` with ``source="ground_truth"``.
    """
    pairs = list(pairs)
    labels = [f"pair{i}" for i in range(len(pairs))] if names is None else list(names)
    if not pairs or len(labels) != len(pairs):
        raise ConfigError("sigma.calibration: need one name per (estimate, ground truth) pair")
    if evaluated is not None and evaluated in labels:
        raise ConfigError(
            f"sigma.calibration: {evaluated!r} is both calibrated on and evaluated "
            "(ground-truth leakage); calibrate on other drives")
    ks = [horizon_steps(est.t_s, horizon_s) if kind == "relative" else 1 for est, _ in pairs]
    errs = [step_errors(est, gt, kind, steps=k) for (est, gt), k in zip(pairs, ks, strict=True)]
    e_p = np.concatenate([e[0] for e in errs])[:, list(_axes(kind, axes))]
    with_rot = kind == "relative" if orientation is None else orientation
    e_r = np.concatenate([e[1] for e in errs]) if with_rot else None
    return _sigma_from_errors(e_p, e_r, kind, ", ".join(labels), about,
                              _steps_note(max(ks), horizon_s))


def tracks_vs_truth(
    vo: Trajectory | None, gt_cam0: Trajectory | None, imu: Trajectory | None,
    gps: Trajectory | None, gps_jumped: np.ndarray | None, truth_level: Trajectory | None,
    real: np.ndarray | None = None, gps_truth: Trajectory | None = None,
) -> dict[str, tuple[Trajectory, Trajectory, str]]:
    """Per sensor, ``(track, ground truth on the same timestamps, kind)`` to calibrate on.

    Parameters
    ----------
    vo, gt_cam0 : the VO track and the camera ground truth (cam0_first/cam0), or None.
    imu : the dead-reckoning track (level/imu), or None.
    gps, gps_jumped : the GPS-alone track (level/imu) and its (M,) injected-jump flags.
    truth_level : the OXTS truth (level/imu), or None (then no IMU or GPS entry).
    real : (N,) bool over ``truth_level``, False for records the logger filled in (their
        truth is made up, so the IMU is not calibrated on them).
    gps_truth : the truth the GPS is compared with where there is no ``truth_level``: a
        truth of positions only (level/imu, rotations not a truth), which calibrates the
        GPS (absolute positions) but no relative sensor (its increments need the attitude).

    Kinds: ``"relative"`` for VO and IMU (per-step increments), ``"absolute"`` for GPS. The
    IMU is matched to the nearest truth pose within half a sample (injected timestamp jitter
    stays under that); a GPS sigma models the nominal noise, so injected multipath jumps are
    left out (they are what the innovation gates must catch).
    """
    out: dict[str, tuple[Trajectory, Trajectory, str]] = {}
    if vo is not None and gt_cam0 is not None:
        out["vision"] = (vo, gt_cam0, "relative")
    if imu is not None and truth_level is not None:
        tol_s = 0.5 * float(np.min(np.diff(truth_level.t_s))) if len(truth_level) > 1 else 1e-3
        ref = truth_level.slice(real) if real is not None else truth_level
        out["imu"] = (*match_times(imu, ref, tol_s=tol_s), "relative")
    gps_ref = truth_level if truth_level is not None else gps_truth
    if gps is not None and gps_ref is not None:
        track = gps
        if gps_jumped is not None and gps_jumped.any() and len(gps_jumped) == len(gps) \
                and (~gps_jumped).sum() >= 2:
            track = gps.slice(~gps_jumped)
        out["gps"] = (*_gps_vs_truth(track, gps_ref), "absolute")
    return out


def _gps_vs_truth(track: Trajectory, truth: Trajectory) -> tuple[Trajectory, Trajectory]:
    """The GPS track and the truth at its times: fixes stamped on the truth's records are
    matched to them (:func:`match_times`); where some are not (an NMEA log's fixes, on the
    receiver's clock) the truth is interpolated at the fixes inside its time span."""
    i, _ = associate(track.t_s, truth.t_s, 1e-3)
    if len(i) == len(track):
        return match_times(track, truth)
    sub = track.slice((track.t_s >= truth.t_s[0]) & (track.t_s <= truth.t_s[-1]))
    if len(sub) < 2:
        raise FusionError("sigma: fewer than two GPS fixes inside the ground truth's time span")
    T = interpolate_poses(truth.t_s, truth.T_world_body, sub.t_s)
    return sub, Trajectory(sub.t_s, T, truth.world, truth.body)


def calibrate_on_drives(
    tracks: Mapping[str, Mapping[str, tuple[Trajectory, Trajectory, str]]], evaluated: str,
    keep: Iterable[str] | None = None, about: str = "zero",
    horizons_s: Mapping[str, float] | None = None,
) -> dict[str, SensorSigma]:
    """Sigmas calibrated on other drives: ``{drive: {sensor: (track, truth, kind)}}``.

    Pools each sensor's errors over the drives (:func:`calibrate`, which refuses the
    evaluated drive itself as leakage); ``keep`` limits the sensors returned; ``about`` as
    :func:`sigma_from_ground_truth`; ``horizons_s``: the horizon of each sensor named
    (:func:`sigma_from_ground_truth`; 0 for the others).
    """
    pairs: dict[str, list[tuple[Trajectory, Trajectory]]] = {}
    kinds: dict[str, str] = {}
    for per_sensor in tracks.values():
        for sensor, (est, ref, kind) in per_sensor.items():
            pairs.setdefault(sensor, []).append((est, ref))
            kinds[sensor] = kind
    keep = None if keep is None else set(keep)
    horizons = dict(horizons_s or {})
    return {s: calibrate(p, kinds[s], names=list(tracks), evaluated=evaluated, about=about,
                         horizon_s=horizons.get(s, 0.0))
            for s, p in pairs.items() if keep is None or s in keep}


