"""Online fusion: feed sensor samples and stereo frames one at a time, get the causal pose.

:class:`OnlineFusion` wraps the joint filter's step-able core
(:class:`odofuse.fusion.joint.JointFilter`, the very object :func:`odofuse.fusion.run_joint`
runs in batch), so its output equals the batch filter's causal track
(``FusionResult.info["T_level_imu_filtered"]``) on the same inputs: ``T_level_imu`` with
GPS, ``T_level_imu_track`` without (relative to the first epoch's pose, as the fixed-point
smoother re-estimates it). Stereo frames go
through odofuse's frame-to-frame VO (:func:`odofuse.vision.vo.frame_features`,
:func:`odofuse.vision.vo.estimate_pair`).

Epochs (the filter's frames): with vision, each stereo frame (:meth:`add_stereo`, or an
already computed relative pose through :meth:`add_vo`) is one epoch; without, each IMU
sample (:meth:`add_imu`) is. An epoch takes the latest IMU sample and GPS fix (level frame,
:meth:`add_gps`) stamped within ``tol_s`` of it: add a fix before the IMU sample (or frame)
it belongs to. Each epoch returns an :class:`OnlinePose` (the causal pose ``T_level_imu``,
velocity, position covariance, IMU gap flag). What the batch run has and the online one
does not: IMU gap fills are found by their shape over neighbouring samples in batch
(:func:`odofuse.fusion.inputs.gapfilled_imu_samples`); online only the logger's flag
(``add_imu(..., filled=True)``) marks them. The initial state must be given (e.g.
:func:`odofuse.core.imu.initial_state` over the first seconds of fixes, as the pipeline).

Bad samples: a sample with a non-finite time or value, or with a time not after the last
kept sample of its stream (a repeat or a reversal; :mod:`odofuse.core.sample_checks`), is
an error (``on_bad_sample="error"``, a :class:`odofuse.errors.FusionError` that names the
sample; the filter is left as it was, so the caller may go on) or is dropped and counted
in :attr:`OnlineFusion.skipped` (``on_bad_sample="skip"``). An epoch whose samples would
turn the filter state non-finite (finite but absurd values) is undone and handled the same
way, so the state stays finite; skipping, it is run again without its GPS fix and VO pose
(the IMU sample alone) and dropped only if that fails too. A non-finite VO pose leaves its
frame an epoch without VO.

IMU gaps: an interval between epochs longer than ``max_imu_gap_s`` is not integrated as
one IMU step (its error outgrows the covariance that step claims): the filter bridges it
with its constant-velocity model, whose process noise grows the covariance, and flags the
pose (``OnlinePose.imu_gap``, ``imu_gap_s``), as it does an epoch without an IMU sample.

Example (README "Online"): ``OnlineFusion(init, sigmas, sensors={"imu", "gps"})`` then
``add_gps``/``add_imu`` per sample.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from odofuse.core.imu.state import ImuBias
from odofuse.core.sample_checks import sample_fault
from odofuse.core.types import StereoCalib
from odofuse.errors import FusionError
from odofuse.fusion.eskf import POS
from odofuse.fusion.joint import JointEpoch, JointFilter, JointParams, anchored_pose, make_filter
from odofuse.fusion.joint.prior import with_imu_grade, with_imu_records
from odofuse.fusion.vo_frames import vo_in_imu

__all__ = ["OnlineFusion", "OnlinePose", "BAD_SAMPLE_POLICIES", "MAX_IMU_GAP_S"]

BAD_SAMPLE_POLICIES = ("error", "skip")
"""Values of ``OnlineFusion(on_bad_sample=...)``."""

MAX_IMU_GAP_S = 0.5
"""Default longest interval (s) integrated as one IMU step. Five sample periods at 10 Hz
(KITTI raw OXTS, the synthetic drives; the longest interval of the 100 KITTI raw drives in
``../shared/data`` is 0.13 s). From the true state, one trapezoid step across 0.5 s errs by
0.080 m (2-D, 95th percentile over the KITTI raw starts at >= 2 m/s) against the 0.092 m
that its process noise claims; across 0.7 s, 0.151 m against 0.109 m, and across 1 s 0.354
against 0.130 m. The constant-velocity step that bridges a longer gap claims more than
its error (2-D std 0.38 m at 0.5 s, 1.53 m at 1 s; 95th percentile of its error 0.31 m,
1.24 m). Command: ``python benchmarks/bench_imu_gap.py``."""

NONFINITE_STATE = "nonfinite_state"
"""Reason counted when an epoch's samples would turn the filter state non-finite."""


@dataclass(frozen=True)
class OnlinePose(JointEpoch):
    """The causal pose after one epoch (:class:`odofuse.fusion.joint.JointEpoch`, plus:).

    Attributes
    ----------
    cov_pos_m2 : (3, 3) position covariance (level frame, m^2).
    imu_gap : the interval ending here was bridged without the IMU (constant velocity):
        longer than ``max_imu_gap_s``, or an end of it had no IMU sample. Always False
        when the IMU is not among the sensors.
    imu_gap_s : length of that interval (s); 0.0 when it was integrated from the IMU.
    T_level_imu_track : (4, 4) without GPS (and with ``fusion.joint.smoother.fixed_point``):
        the pose relative to the first epoch's, as a fixed-point smoother re-estimates that
        pose, written from the first epoch's pose: the batch run's causal track
        (:func:`odofuse.fusion.joint.anchored_pose`); None with GPS, whose
        ``T_level_imu`` is the track.
    """

    cov_pos_m2: np.ndarray
    imu_gap: bool
    imu_gap_s: float
    T_level_imu_track: np.ndarray | None


class OnlineFusion:
    """Causal joint ESKF fed one sample at a time (see the module docstring).

    Parameters
    ----------
    init : initial state in the level frame (``p_level_m``, ``v_level_mps``,
        ``R_level_imu``; ``odofuse.core.imu.InitialState``). The batch run of a model with
        VO and the IMU starts from its roll and pitch aligned over the first
        ``fusion.joint.vo.align_window_s`` of VO (``odofuse.fusion.joint.initial_alignment``);
        an online run starts from the state it is given (align the first frames with
        ``odofuse.fusion.vo_alignment.align_with_vo`` before the filter starts). The batch
        run's causal track of a model with GPS starts from ``FusionInputs.init_causal``,
        made from the first ``imu.align_window_s`` of the fixes after the first that shows
        a course (decision 0033).
    sigmas : ``{"vision" | "gps": SensorSigma-like}`` (``position_m``, ``orientation_rad``)
        for the sensors fused.
    params : the joint filter's settings (defaults if None).
    sensors : subset of {"imu", "vision", "gps"} (default: imu and gps).
    calib : rectified stereo calibration with ``T_cam0_imu``, needed with vision.
    vo, depth : ``odofuse.vision.vo.VoParams`` / ``odofuse.vision.depth.DepthParams`` of
        :meth:`add_stereo` (None: the pipeline's default, ``vo=klt_f2f`` with the stereo it
        brings, ``depth=ncc_sub``, composed from the config by
        ``odofuse.pipeline.presets.vision_preset``).
    tol_s : largest time difference (s) between an epoch and the IMU sample / GPS fix it
        takes.
    on_bad_sample : ``"error"`` (raise on a bad sample) or ``"skip"`` (drop it and count
        it in :attr:`skipped`).
    max_imu_gap_s : longest interval (s) between epochs integrated as one IMU step
        (:data:`MAX_IMU_GAP_S`); ``float("inf")`` integrates every interval.
    imu_bias : the IMU's initial biases (``odofuse.core.imu.ImuBias``, e.g.
        ``DeadReckoning.bias()`` of a rest at the start), the filter's starting biases with
        at least their stds; None: zero.
    imu_grade : the IMU's class, a name of ``odofuse.core.noise.IMU_GRADES`` (KITTI's
        ``"oxts_rt3003"``): with VO, the gyro's bias prior about the vertical is the grade's
        where ``params`` sets none, as the batch run takes it from ``Sequence.imu_grade``
        (``odofuse.fusion.joint.prior.with_imu_grade``, decision 0031); None: unknown.
    imu_rates, imu_gyro_noise_density_radps_per_sqrt_hz : what the IMU's rates are
        (``"interval_mean"`` or ``"instantaneous"``) and their noise density, as
        ``Sequence.imu_rates`` and ``Sequence.imu_gyro_noise_density_radps_per_sqrt_hz``
        give them to the batch run: with VO they set the gyro's end-sample weight and
        noise density where ``params`` sets none
        (``odofuse.fusion.joint.prior.with_imu_records``, decision 0035); None: unknown.

    Attributes
    ----------
    skipped : ``Counter`` of the samples dropped, keyed ``"<stream>.<reason>"``: streams
        ``imu``, ``gps``, ``frame`` (an epoch's time), ``vo`` (a non-finite VO pose) and
        ``epoch`` (reason ``nonfinite_state``: an epoch undone); reasons ``nonfinite`` and
        ``out_of_order``.
    n_imu_gaps : number of poses flagged ``imu_gap``.
    """

    def __init__(self, init: Any, sigmas: Mapping[str, Any], params: JointParams | None = None,
                 sensors: Iterable[str] = ("imu", "gps"), calib: StereoCalib | None = None,
                 vo: Any = None, depth: Any = None, tol_s: float = 0.02,
                 on_bad_sample: str = "error", max_imu_gap_s: float = MAX_IMU_GAP_S,
                 imu_bias: ImuBias | None = None, imu_grade: str | None = None,
                 imu_rates: str | None = None,
                 imu_gyro_noise_density_radps_per_sqrt_hz: float | None = None) -> None:
        sensors = frozenset(sensors)
        bad = sensors - {"imu", "vision", "gps"}
        if bad:
            raise FusionError(f"OnlineFusion: unknown sensors {sorted(bad)}; use imu, vision, gps")
        if on_bad_sample not in BAD_SAMPLE_POLICIES:
            raise FusionError(f"OnlineFusion: on_bad_sample must be one of "
                              f"{list(BAD_SAMPLE_POLICIES)}, got {on_bad_sample!r}")
        if not float(max_imu_gap_s) > 0:
            raise FusionError(f"OnlineFusion: max_imu_gap_s must be > 0, got {max_imu_gap_s}")
        self.params = with_imu_records(with_imu_grade(params or JointParams(), imu_grade),
                                       imu_rates, imu_gyro_noise_density_radps_per_sqrt_hz)
        self.sensors = sensors
        self.use_vo = "vision" in sensors
        if self.use_vo and (calib is None or calib.T_cam0_imu is None):
            raise FusionError("OnlineFusion: vision needs calib with T_cam0_imu")
        self.calib = calib
        self.tol_s = float(tol_s)
        self.on_bad_sample = on_bad_sample
        self.max_imu_gap_s = float(max_imu_gap_s)
        self.filter = make_filter(
            init, self.params, use_imu="imu" in sensors, use_vo=self.use_vo,
            use_gps="gps" in sensors, gps_sigma=sigmas.get("gps"), vo_sigma=sigmas.get("vision"),
            T_cam0_imu=None if calib is None else calib.T_cam0_imu, who="OnlineFusion",
            imu_bias=imu_bias)
        self.skipped: Counter[str] = Counter()
        self.n_imu_gaps = 0
        self._imu: tuple[float, np.ndarray, np.ndarray, bool] | None = None
        self._gps: tuple[float, np.ndarray] | None = None
        self._t_imu: float | None = None  # last IMU sample kept
        self._t_gps: float | None = None  # last GPS fix kept
        self._vo_cfg = (vo, depth)
        self._vo_state: tuple[Any, Any, np.ndarray | None] | None = None  # (det, feats, guess)
        self._t_last: float | None = None
        self._imu_at_last = False  # the last epoch had an IMU sample
        # without GPS the track is relative to the first epoch, re-estimated by a fixed-point
        # smoother (odofuse.fusion.fixed_point), as in the batch run
        self._relative = "gps" not in sensors and self.params.smoother.fixed_point
        self._T_anchor_then: np.ndarray | None = None

    # -- bad samples -------------------------------------------------------------------
    def _bad(self, who: str, stream: str, reason: str, detail: str) -> None:
        """Raise (``on_bad_sample="error"``) or count (``"skip"``) one bad sample."""
        if self.on_bad_sample == "error":
            raise FusionError(f"OnlineFusion.{who}: bad {stream} sample: {detail} "
                              f"({reason}; on_bad_sample='skip' drops and counts such samples)")
        self.skipped[f"{stream}.{reason}"] += 1

    # -- samples -----------------------------------------------------------------------
    def add_gps(self, t_s: float, p_level_m: np.ndarray) -> None:
        """Buffer a GPS fix (level frame, m) for the epoch within ``tol_s`` of ``t_s``."""
        p = np.asarray(p_level_m, float)
        if p.shape != (3,):
            raise FusionError(f"OnlineFusion.add_gps: p_level_m must be (3,), got {p.shape}")
        fault = sample_fault(t_s, {"p_level_m": p}, self._t_gps)
        if fault is not None:
            self._bad("add_gps", "gps", *fault)
            return
        self._t_gps = float(t_s)
        self._gps = (float(t_s), p)

    def add_imu(self, t_s: float, accel_mps2: np.ndarray, gyro_radps: np.ndarray,
                filled: bool = False) -> OnlinePose | None:
        """An IMU sample (IMU frame; specific force with gravity, m/s^2; rate, rad/s).

        Without vision it is an epoch and its causal pose is returned (None when the
        sample is skipped as bad); with vision it is buffered for the next frame (returns
        None). ``filled``: a record the logger filled in (no measurement).
        """
        f = np.asarray(accel_mps2, float)
        w = np.asarray(gyro_radps, float)
        if f.shape != (3,) or w.shape != (3,):
            raise FusionError("OnlineFusion.add_imu: accel_mps2 and gyro_radps must be (3,)")
        fault = sample_fault(t_s, {"accel_mps2": f, "gyro_radps": w}, self._t_imu)
        if fault is not None:
            self._bad("add_imu", "imu", *fault)
            return None
        self._t_imu = float(t_s)
        self._imu = (float(t_s), f, w, bool(filled))
        if self.use_vo:
            return None
        return self._epoch(float(t_s), None, "add_imu")

    def add_vo(self, t_s: float, T_prev_curr_cam0: np.ndarray | None) -> OnlinePose | None:
        """A stereo frame's VO result: pose of cam0 at ``t_s`` in cam0 at the previous
        frame (None: the first frame, or a failed pair). Returns the causal pose (None when
        the frame is skipped as bad; a non-finite pose alone leaves the frame an epoch
        without VO)."""
        if not self.use_vo:
            raise FusionError("OnlineFusion.add_vo: vision is not among the sensors")
        if not self._frame_ok(t_s, "add_vo"):
            return None
        T_rel = None
        if T_prev_curr_cam0 is not None:
            T = np.asarray(T_prev_curr_cam0, float)
            if T.shape != (4, 4):
                raise FusionError(f"OnlineFusion.add_vo: T_prev_curr_cam0 must be (4, 4), "
                                  f"got {T.shape}")
            fault = sample_fault(t_s, {"T_prev_curr_cam0": T}, None)
            if fault is not None:
                self._bad("add_vo", "vo", *fault)
            else:
                T_rel = vo_in_imu(T, np.asarray(self.calib.T_cam0_imu, float))
        return self._epoch(float(t_s), T_rel, "add_vo")

    def add_stereo(self, t_s: float, left: np.ndarray, right: np.ndarray) -> OnlinePose | None:
        """A rectified stereo pair (uint8 images): VO against the previous pair, then the
        epoch. Returns the causal pose (None when the frame is skipped as bad: its pair is
        then not used, and the next one is matched against the last pair kept)."""
        from odofuse.vision.vo import estimate_pair, frame_features

        if not self.use_vo:
            raise FusionError("OnlineFusion.add_stereo: vision is not among the sensors")
        if not self._frame_ok(t_s, "add_stereo"):
            return None
        vo, depth = self._vo_cfg
        if vo is None or depth is None:
            from odofuse.pipeline.presets import vision_preset

            default_vo, default_depth = vision_preset("klt_f2f")
            vo, depth = vo or default_vo, depth or default_depth
            self._vo_cfg = (vo, depth)
        if self._vo_state is None:
            self._vo_state = (vo.make_detector(), None, None)
        det, prev, guess = self._vo_state
        curr = frame_features(left, right, self.calib, vo, depth, det)
        T_pc = None
        if prev is not None:
            est = estimate_pair(prev, curr, self.calib, vo, guess)
            T_pc = est.T_prev_curr
        self._vo_state = (det, curr, T_pc)
        return self.add_vo(t_s, T_pc)

    def _frame_ok(self, t_s: float, who: str) -> bool:
        """Whether a frame's time is finite and after the last epoch (else raise or count)."""
        fault = sample_fault(t_s, {}, self._t_last)
        if fault is not None:
            self._bad(who, "frame", *fault)
            return False
        return True

    # -- the epoch ---------------------------------------------------------------------
    def _take(self, buf: tuple | None, t_s: float) -> tuple | None:
        return buf if buf is not None and abs(buf[0] - t_s) <= self.tol_s else None

    def _epoch(self, t_s: float, vo_T: np.ndarray | None, who: str) -> OnlinePose | None:
        if self._t_last is not None and not t_s > self._t_last:
            raise FusionError(f"OnlineFusion: epoch at {t_s} s is not after {self._t_last} s")
        imu = self._take(self._imu, t_s)
        gps = self._take(self._gps, t_s)
        f = w = None
        filled = False
        if imu is not None:
            _, f, w, filled = imu
        gap_s, too_long = 0.0, False
        if self.filter.use_imu and self._t_last is not None:
            dt = t_s - self._t_last
            too_long = dt > self.max_imu_gap_s
            if too_long or f is None or not self._imu_at_last:
                gap_s = dt
        skip_fix = bool(filled and self.params.gps.skip_gapfilled)
        z = None if gps is None else gps[1]
        vo_T = vo_T if self.filter.n_frames > 0 else None
        step = (t_s, f, w, filled and self.params.imu.skip_gapfilled)
        ep = self._try_step(*step, vo_T, z, skip_fix, too_long)
        if ep is None:
            self._bad(who, "epoch", NONFINITE_STATE,
                      f"the epoch at t = {t_s!r} s would turn the filter state non-finite "
                      f"(IMU sample {None if f is None else (f.tolist(), w.tolist())}, GPS fix "
                      f"{None if z is None else z.tolist()}, VO pose "
                      f"{'none' if vo_T is None else 'given'}); it is undone")
            if z is not None or vo_T is not None:  # skip: again without the fix and VO
                ep = self._try_step(*step, None, None, False, too_long)
            if ep is None:
                return None
        self._gps = None if gps is not None else self._gps
        self._t_last = t_s
        self._imu_at_last = f is not None
        self.n_imu_gaps += int(gap_s > 0)
        P = self.filter.kf.P[POS, POS].copy()
        track = None
        if ep.T_level_imu_anchor is not None:
            if self._T_anchor_then is None:
                self._T_anchor_then = ep.T_level_imu
            track = anchored_pose(ep.T_level_imu, ep.T_level_imu_anchor, self._T_anchor_then)
        return OnlinePose(ep.t_s, ep.T_level_imu, ep.v_level_mps, ep.spread_m, ep.gps_used,
                          ep.T_level_imu_anchor, P, gap_s > 0, gap_s, track)

    def _try_step(self, t_s: float, f: np.ndarray | None, w: np.ndarray | None, filled: bool,
                  vo_T: np.ndarray | None, z: np.ndarray | None, skip_fix: bool,
                  imu_gap: bool) -> JointEpoch | None:
        """One ``JointFilter.step``, undone (None) where it turns the state non-finite."""
        saved = _snapshot(self.filter)
        try:
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # checked:
                ep = self.filter.step(t_s, f, w, filled, vo_T, z, skip_fix, imu_gap=imu_gap,
                                      anchor=self._relative and self.filter.n_frames == 0)
            if _finite(self.filter):
                return ep
        except np.linalg.LinAlgError:  # a singular innovation covariance (infinite values)
            pass
        _restore(self.filter, saved)
        return None


def _snapshot(filt: JointFilter) -> tuple[dict, dict, dict]:
    """What :func:`_restore` needs to undo one ``JointFilter.step``: the attributes of the
    filter and of its state by reference (a step replaces its arrays, it does not write into
    them) and the lengths of their lists (a step appends to them)."""
    lens = {k: len(v) for k, v in vars(filt).items() if isinstance(v, list)}
    return dict(vars(filt)), dict(vars(filt.kf)), lens


def _restore(filt: JointFilter, saved: tuple[dict, dict, dict]) -> None:
    """Put the filter back as :func:`_snapshot` saw it."""
    attrs, kf_attrs, lens = saved
    vars(filt).clear()
    vars(filt).update(attrs)
    vars(filt.kf).clear()
    vars(filt.kf).update(kf_attrs)
    for k, n in lens.items():
        del getattr(filt, k)[n:]


def _finite(filt: JointFilter) -> bool:
    """Whether the filter's nominal state, covariance and GPS log-likelihood are all finite
    (a sum is finite only when every term is; one so large that the sum overflows counts as
    non-finite)."""
    kf = filt.kf
    parts = (kf.P, kf.p, kf.v, kf.R, kf.ba, kf.bg, kf.mount, kf.clone_p, kf.clone_R)
    return math.isfinite(np.add.reduce(np.concatenate([a.ravel() for a in parts]))
                         + filt.gps_loglik)
