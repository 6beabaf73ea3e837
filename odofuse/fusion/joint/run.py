"""The joint filter's batch run (:func:`run_joint`): every frame of a
:class:`~odofuse.fusion.inputs.FusionInputs` through :class:`JointFilter`, then the RTS pass.

The filter is described in ``docs/joint_filter.md``; the measured choices behind its
defaults are decision records in ``docs/decisions/``.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, cast

import numpy as np

from odofuse.core.geometry import make_T
from odofuse.core.timing import associate
from odofuse.core.types import Trajectory
from odofuse.errors import FusionError
from odofuse.fusion.cross_covariance import (
    filtered_cross_covariance,
    smoothed_cross_covariance,
)
from odofuse.fusion.eskf import ATT, POS
from odofuse.fusion.inputs import (
    FusionInputs,
    align_gps,
    align_gps_cov,
    align_speed,
    gapfilled_imu_samples,
)
from odofuse.fusion.joint.filter import JointFilter, anchored_pose, make_filter
from odofuse.fusion.joint.prior import vo_gyro_end_weight
from odofuse.fusion.joint.settings import JointParams
from odofuse.fusion.result import FusionResult
from odofuse.fusion.vo_alignment import VoAlignment, align_with_vo

if TYPE_CHECKING:
    from odofuse.core.imu import InitialState

_POS_ATT = np.ix_(*2 * (np.r_[POS.start:POS.stop, ATT.start:ATT.stop],))
"""Index of the (6, 6) ``[position, attitude]`` block of the error covariance."""

__all__ = ["filter_for", "initial_alignment", "run_joint"]


def _stamped(t_s: np.ndarray, t_fix_s: np.ndarray, tol_s: float = 1e-3) -> np.ndarray:
    """(N,) bool: frames ``t_s`` that carry a fix stamped within ``tol_s`` of the frame
    (:func:`odofuse.core.timing.associate`)."""
    out = np.zeros(len(t_s), bool)
    i_frame, _ = associate(np.asarray(t_s, float), np.sort(np.asarray(t_fix_s, float)), tol_s)
    out[i_frame] = True
    return out



def initial_alignment(inputs: FusionInputs, params: JointParams,
                      sensors: frozenset[str], init: InitialState | None = None) -> VoAlignment:
    """The initial state :func:`filter_for` starts from: ``init`` (None: ``inputs.init``)
    with, for a model that fuses VO and the IMU and ``fusion.joint.vo.align_window_s > 0``,
    its roll, pitch and velocity from VO and the accelerometer (:func:`align_with_vo`)."""
    start = inputs.init if init is None else init
    none = VoAlignment(start, np.zeros(2), 0, 0.0)
    if not {"vision", "imu"} <= sensors or params.vo.align_window_s <= 0 \
            or inputs.imu is None or inputs.vo_T_prev_curr is None:
        return none
    bias = inputs.imu_bias
    accel, gyro = inputs.imu.accel_mps2, inputs.imu.gyro_radps
    if bias is not None:
        accel, gyro = accel - bias.accel_mps2, gyro - bias.gyro_radps
    return align_with_vo(start, inputs.t_s, accel, gyro, inputs.vo_T_imuprev_imucurr(),
                         inputs.vo_failed, params.vo.align_window_s, params.imu.gravity_mps2,
                         vo_gyro_end_weight(params), params.vo.align_rollpitch_sigma_rad)


def filter_for(inputs: FusionInputs, params: JointParams, sensors: frozenset[str],
               record: bool = False, init: object | None = None) -> JointFilter:
    """The :class:`JointFilter` that :func:`run_joint` runs over ``inputs`` with ``sensors``
    (sigmas from ``inputs.sigmas``), from ``init`` (None: :func:`initial_alignment`'s)."""
    if "imu" in sensors and inputs.imu is None:
        raise FusionError("run_joint: the joint filter needs raw IMU samples (inputs.imu)")
    use_vo, use_gps = "vision" in sensors, "gps" in sensors
    if init is None:
        init = initial_alignment(inputs, params, sensors).init
    return make_filter(init, params, use_imu="imu" in sensors, use_vo=use_vo,
                       use_gps=use_gps, gps_sigma=inputs.sigma("gps") if use_gps else None,
                       vo_sigma=inputs.sigma("vision") if use_vo else None,
                       T_cam0_imu=inputs.T_cam0_imu, record=record,
                       use_speed="speed" in sensors, imu_bias=inputs.imu_bias,
                       imu_records_per_sample=1 if inputs.imu is None
                       else inputs.imu.records_per_sample)


def _per_frame_vo_noise(inputs: FusionInputs,
                        params: JointParams) -> list[np.ndarray | None] | None:
    """The (6, 6) VO noise of each step with ``fusion.joint.vo.noise=per_frame`` (None for a step
    whose VO gave no covariance: the calibrated noise), else None."""
    if params.vo.noise != "per_frame":
        return None
    C = inputs.vo_noise_imu_per_frame() * params.vo.noise_scale
    return [c if np.all(np.isfinite(c)) else None for c in C]


@dataclass(frozen=True)
class _Forward:
    """What one forward pass of :func:`_forward` recorded per frame (N frames)."""

    T: np.ndarray  # (N, 4, 4) T_level_imu
    spread: np.ndarray  # (N,) sqrt(trace(P_pos)) (m)
    cov: np.ndarray  # (N, 6, 6) [position, attitude] block of the error covariance
    v: np.ndarray
    ba: np.ndarray
    bg: np.ndarray
    mount: np.ndarray
    bore: np.ndarray  # VO's boresight pitch and yaw (rad), with VO
    vo_scale: np.ndarray  # VO's distance scale-factor error, with VO
    drift: np.ndarray  # VO's rotation drift (rad/m, IMU frame), with VO
    scale: np.ndarray  # the speed sensor's scale-factor error, with speed
    fp_T: np.ndarray  # the fixed-point estimate of the anchor's pose (NaN without)
    fp_cov: np.ndarray  # its covariance
    fp_cross: np.ndarray  # Cov(x_k, x_anchor)


@dataclass(frozen=True)
class _Streams:
    """The measurements of each frame that a forward pass feeds :meth:`JointFilter.step`
    (None where the sensor is not fused), the same for every pass over the same inputs."""

    vo_T: np.ndarray | None  # (N-1, 4, 4) VO steps in the IMU frame
    vo_C: list[np.ndarray | None] | None  # per-frame VO noise (vo.noise=per_frame)
    z_gps: np.ndarray | None  # (N, 3) fix at each frame (NaN: none)
    c_gps: np.ndarray | None  # (N, 3, 3) its stated covariance
    z_speed: np.ndarray | None  # (N,) forward speed
    f: np.ndarray | None  # (N, 3) specific force
    w: np.ndarray | None  # (N, 3) rates
    gapfilled: np.ndarray  # (N,) bool: IMU samples skipped as gap-filled
    gps_gapfilled: np.ndarray  # (N,) bool: fixes skipped with them


def _streams(filt: JointFilter, inputs: FusionInputs, params: JointParams) -> _Streams:
    """The per-frame measurements of the sensors ``filt`` fuses."""
    use_imu, use_vo, use_gps = filt.use_imu, filt.use_vo, filt.use_gps
    n = inputs.n
    detected = np.zeros(n, bool)
    if use_imu:
        assert inputs.imu is not None  # filter_for checked it
        detected = gapfilled_imu_samples(inputs.imu)
        if inputs.imu_filled is not None:
            detected = detected | inputs.imu_filled
    # A GPS fix stamped with a gap-filled inertial record is part of the same filled
    # record of an integrated GNSS/INS (KITTI OXTS): it measures nothing either.
    gps_gapfilled = np.zeros(n, bool)
    if use_gps and use_imu and params.gps.skip_gapfilled:
        assert inputs.gps is not None  # use_gps: inputs.available() has it
        gps_gapfilled = detected & _stamped(inputs.t_s, inputs.gps.t_s)
    imu = inputs.imu if use_imu else None
    return _Streams(
        vo_T=inputs.vo_T_imuprev_imucurr() if use_vo else None,
        vo_C=_per_frame_vo_noise(inputs, params) if use_vo else None,
        z_gps=align_gps(inputs.t_s, inputs.gps) if use_gps else None,
        c_gps=align_gps_cov(inputs.t_s, inputs.gps) if use_gps else None,
        z_speed=align_speed(inputs.t_s, inputs.speed) if filt.use_speed else None,
        f=None if imu is None else imu.accel_mps2, w=None if imu is None else imu.gyro_radps,
        gapfilled=detected if params.imu.skip_gapfilled else np.zeros(n, bool),
        gps_gapfilled=gps_gapfilled)


def _forward(filt: JointFilter, inputs: FusionInputs, m: _Streams,
             fp_anchor: int | None) -> _Forward:
    """Every frame of ``inputs`` through ``filt`` with the measurements ``m`` (the fixed
    point's anchor at frame ``fp_anchor``, or none), and what each frame's state was after
    it."""
    vo_T, vo_C, z_gps, c_gps, z_speed = m.vo_T, m.vo_C, m.z_gps, m.c_gps, m.z_speed
    f, w, gapfilled, gps_gapfilled = m.f, m.w, m.gapfilled, m.gps_gapfilled
    n = inputs.n
    T = np.empty((n, 4, 4))
    v_out, ba_out, bg_out = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
    mount_out = np.empty((n, 2))
    bore_out, vo_scale_out = np.zeros((n, 2)), np.zeros(n)
    drift_out, scale_out = np.zeros((n, 3)), np.zeros(n)
    spread = np.empty(n)
    cov = np.empty((n, 6, 6))
    kf = filt.kf
    fp_T = np.full((n, 4, 4), np.nan)
    fp_cov = np.full((n, 6, 6), np.nan)
    fp_cross = np.full((n, 6, 6), np.nan)
    for k in range(n):
        vo_k = None
        # each array is there exactly when its sensor is fused
        if vo_T is not None and k > 0 and not cast(np.ndarray, inputs.vo_failed)[k - 1]:
            vo_k = vo_T[k - 1]
        ep = filt.step(inputs.t_s[k], None if f is None else f[k], None if w is None else w[k],
                       bool(gapfilled[k]), vo_k, None if z_gps is None else z_gps[k],
                       bool(gps_gapfilled[k]),
                       speed_mps=None if z_speed is None else float(z_speed[k]),
                       vo_noise=None if vo_C is None or vo_k is None else vo_C[k - 1],
                       gps_cov_m2=None if c_gps is None else c_gps[k], anchor=k == fp_anchor)
        T[k] = ep.T_level_imu
        v_out[k], ba_out[k], bg_out[k] = kf.v, kf.ba, kf.bg
        mount_out[k] = kf.mount
        bore_out[k], vo_scale_out[k], drift_out[k] = kf.vo_bore, kf.vo_scale[0], kf.vo_drift
        scale_out[k] = kf.speed_scale[0]
        spread[k] = ep.spread_m
        cov[k] = kf.P[_POS_ATT]
        if kf.fixed_point is not None:
            fp_T[k] = ep.T_level_imu_anchor
            fp_cov[k], fp_cross[k] = kf.fixed_point.P_aa, kf.fixed_point.cross_pos_att()
    return _Forward(T, spread, cov, v_out, ba_out, bg_out, mount_out, bore_out, vo_scale_out,
                    drift_out, scale_out, fp_T, fp_cov, fp_cross)


def run_joint(
    inputs: FusionInputs,
    params: JointParams | None = None,
    sensors: frozenset[str] | None = None,
    rng: np.random.Generator | None = None,
) -> FusionResult:
    """Run the joint ESKF over ``inputs`` using only ``sensors``.

    Parameters
    ----------
    inputs : estimator inputs (level frame). params : filter settings (defaults if None).
    sensors : subset of {"imu", "vision", "gps", "speed"}; None uses every sensor present
        (``speed`` needs ``imu``).
    rng : unused (the filter is deterministic); accepted for a uniform estimator API.

    Returns
    -------
    FusionResult with ``T_level_imu`` per frame, ``spread_m = sqrt(trace(P_pos))``, the
    (N, 6, 6) position-and-attitude block of the error covariance (``pos_att_cov``: the
    smoother's where smoothed) and ``info`` holding the GPS gating statistics, velocities
    and biases, the causal track (``T_level_imu_filtered``, ``spread_filtered_m``, its
    covariances ``pos_cov_filtered_m2``, ``pos_att_cov_filtered``), without GPS and with
    the smoother the cross-covariances of each frame's ``[position, attitude]`` errors with
    those of the frames in ``pos_att_cross_anchors`` (frame 0 and the first frame whose
    record was not filled in; ``pos_att_cross``, ``pos_att_cross_filtered``: (anchors, N,
    6, 6), :mod:`odofuse.fusion.cross_covariance`). Without GPS and with
    ``smoother.fixed_point`` the causal track is relative to the anchor (the later of those
    frames, ``fixed_point_anchor``) as a fixed-point smoother re-estimates it
    (:mod:`odofuse.fusion.fixed_point`: ``T_level_imu_anchor_filtered``, its covariance
    ``pos_att_anchor_cov_filtered``, and ``pos_att_cross_filtered`` the cross-covariances
    with it, for ``pos_att_cross_filtered_anchors``; no smoother needed) and, with GPS,
    ``gps_loglik``:
    the Gaussian log-likelihood of the GPS innovations (no ground truth in it; its maximum
    over a noise figure calibrates that figure, ``fusion.joint.motion.pos_rw_m_per_sqrt_s``);
    with VO, ``vo_loglik``, the same of the VO innovations
    (``experiments/vo_noise_from_innovations.py``, decision 0025).
    With GPS and ``inputs.init_causal``, the causal track is a second forward pass from
    that state (``causal_init``: the seconds of fixes it was made from and how; decision
    0033), and the smoother runs over the first pass, from ``inputs.init``; without a
    smoother, the output is that second pass alone.
    """
    del rng
    params = params or JointParams()
    sensors = inputs.available() if sensors is None else frozenset(sensors)
    missing = sensors - inputs.available()
    if missing:
        raise FusionError(f"run_joint: sensors {sorted(missing)} requested but absent from inputs")
    t0 = time.perf_counter()
    smooth = params.smoother.enabled and ("gps" in sensors or params.smoother.without_gps)
    # the causal track of a model with GPS starts from init_causal, a state made from the
    # first fixes that show a course (decision 0033); the smoothed track, which sees every
    # fix, from init
    causal_start = "gps" in sensors and inputs.init_causal is not None \
        and inputs.init_causal is not inputs.init
    aligned = initial_alignment(inputs, params, sensors,
                                inputs.init_causal if causal_start and not smooth else None)
    filt = filter_for(inputs, params, sensors, record=smooth, init=aligned.init)
    use_vo, use_gps = filt.use_vo, filt.use_gps
    # a track without GPS is scored relative to its anchor: its first pose, or the first
    # whose record the logger did not fill in
    real = None if inputs.imu_filled is None else ~np.asarray(inputs.imu_filled, bool)
    anchors = sorted({0, int(np.argmax(real)) if real is not None and real.any() else 0})
    fp_anchor = anchors[-1] if params.smoother.fixed_point and not use_gps else None
    streams = _streams(filt, inputs, params)
    fwd = _forward(filt, inputs, streams, fp_anchor)
    T, spread, cov = fwd.T, fwd.spread, fwd.cov
    v_out, ba_out, bg_out, mount_out = fwd.v, fwd.ba, fwd.bg, fwd.mount
    bore_out, vo_scale_out, drift_out, scale_out = fwd.bore, fwd.vo_scale, fwd.drift, fwd.scale
    gapfilled, gps_gapfilled = streams.gapfilled, streams.gps_gapfilled
    fp_T, fp_cov, fp_cross = fwd.fp_T, fwd.fp_cov, fwd.fp_cross
    filtered_T, filtered_spread, filtered_cov = T.copy(), spread.copy(), cov.copy()
    causal_aligned = aligned if causal_start else None
    if causal_start and smooth:
        causal_aligned = initial_alignment(inputs, params, sensors, inputs.init_causal)
        c = _forward(filter_for(inputs, params, sensors, init=causal_aligned.init), inputs,
                     streams, None)
        filtered_T, filtered_spread, filtered_cov = c.T, c.spread, c.cov
    fixed_point = {}
    if fp_anchor is not None:
        # the causal track relative to the anchor as estimated from every measurement so
        # far: T_a|a (T_a|k)^-1 T_k|k, which is T_a|a at the anchor
        a = fp_anchor
        filtered_T[a:] = anchored_pose(filtered_T[a:], fp_T[a:], filtered_T[a])
        if not smooth:
            T = filtered_T.copy()  # the output is the causal track
        fixed_point = {"fixed_point_anchor": a, "T_level_imu_anchor_filtered": fp_T,
                       "pos_att_anchor_cov_filtered": fp_cov,
                       "pos_att_cross_filtered": fp_cross[None],
                       "pos_att_cross_filtered_anchors": np.array([a])}
    if smooth:
        x_s, P_s = filt.smoothed()
        for k, (x, P) in enumerate(zip(x_s, P_s)):
            T[k] = make_T(x.R, x.p)
            v_out[k], ba_out[k], bg_out[k], mount_out[k] = x.v, x.ba, x.bg, x.mount
            bore_out[k], vo_scale_out[k], drift_out[k] = x.vo_bore, x.vo_scale[0], x.vo_drift
            if filt.use_speed:
                scale_out[k] = x.speed_scale[0]
            spread[k] = np.sqrt(max(float(np.trace(P[POS, POS])), 0.0))
            cov[k] = P[_POS_ATT]
    cross: dict[str, Any] = {}
    if smooth and not use_gps:
        # the errors' cross-covariances with the anchor's give the covariance of the
        # relative error
        pa = _POS_ATT[0].ravel()
        cross = {"pos_att_cross_anchors": np.array(anchors),
                 "pos_att_cross": np.stack([smoothed_cross_covariance(
                     filt.P_f, filt.P_p, filt.F_p, P_s, pa, a) for a in anchors])}
        if fp_anchor is None:
            cross["pos_att_cross_filtered"] = np.stack([filtered_cross_covariance(
                filt.P_f, filt.P_p, filt.F_p, pa, a) for a in anchors])
    cross.update(fixed_point)
    info = {
        "estimator": "joint",
        "sensors": sorted(sensors),
        "v_level_mps": v_out,
        "accel_bias_mps2": ba_out,
        "gyro_bias_radps": bg_out,
        "mount_pitch_yaw_rad": mount_out,
        "vo_bore_pitch_yaw_rad": bore_out,
        "vo_scale": vo_scale_out,
        "vo_drift_rad_per_m": drift_out,
        "gps_mahalanobis2": np.asarray(filt.d2),
        "n_zupt": filt.n_zupt,
        "n_gate_recoveries": filt.n_recover,
        "n_bias_reopened": filt.n_bias_reopened,
        "motion_model": "imu" if filt.use_imu else "constant_velocity",
        "imu_gapfilled": gapfilled,
        "gps_gapfilled": gps_gapfilled,
        "smoothed": smooth,
        "T_level_imu_filtered": filtered_T,
        "spread_filtered_m": filtered_spread,
        "pos_cov_filtered_m2": filtered_cov[:, :3, :3],
        "pos_att_cov_filtered": filtered_cov,
        **cross,
        "seconds": time.perf_counter() - t0,
    }
    if causal_aligned is not None:
        init_c = cast(Any, causal_aligned.init)
        info["causal_init"] = {"gps_used_s": float(getattr(init_c, "gps_used_s", 0.0)),
                               "detail": str(getattr(init_c, "detail", ""))}
    if aligned.frames:
        info["vo_alignment"] = {"frames": aligned.frames, "window_s": aligned.window_s,
                                "tilt_rad": aligned.tilt_rad}
    if use_gps:
        info["gps_loglik"] = float(filt.gps_loglik)
    if use_vo:
        info["vo_loglik"] = float(filt.vo_loglik)
    if filt.use_speed:
        info["n_speed_updates"] = filt.n_speed
        info["speed_scale"] = scale_out
    traj = Trajectory(inputs.t_s, T, world="level", body="imu")
    return FusionResult(traj, spread, n_gps_rejected=filt.n_rejected, info=info,
                        pos_att_cov=cov)
