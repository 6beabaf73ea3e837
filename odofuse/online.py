"""Online fusion: feed sensor samples and stereo frames one at a time, get the causal pose.

:class:`OnlineFusion` wraps the joint filter's step-able core
(:class:`odofuse.fusion.joint.JointFilter`, the very object :func:`odofuse.fusion.run_joint`
runs in batch), so its output equals the batch filter's causal track
(``FusionResult.info["T_level_imu_filtered"]``) on the same inputs. Stereo frames go
through odofuse's frame-to-frame VO (:func:`odofuse.vision.vo.frame_features`,
:func:`odofuse.vision.vo.estimate_pair`).

Epochs (the filter's frames): with vision, each stereo frame (:meth:`add_stereo`, or an
already computed relative pose through :meth:`add_vo`) is one epoch; without, each IMU
sample (:meth:`add_imu`) is. An epoch takes the latest IMU sample and GPS fix (level frame,
:meth:`add_gps`) stamped within ``tol_s`` of it: add a fix before the IMU sample (or frame)
it belongs to. Each epoch returns a :class:`odofuse.fusion.joint.JointEpoch` (the causal
pose ``T_level_imu``, velocity, position spread). What the batch run has and the online one
does not: IMU gap fills are found by their shape over neighbouring samples in batch
(:func:`odofuse.fusion.inputs.gapfilled_imu_samples`); online only the logger's flag
(``add_imu(..., filled=True)``) marks them. The initial state must be given (e.g.
:func:`odofuse.core.imu.initial_state` over the first seconds of fixes, as the pipeline).

Example (README "Online"): ``OnlineFusion(init, sigmas, sensors={"imu", "gps"})`` then
``add_gps``/``add_imu`` per sample.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from odofuse.core.types import StereoCalib
from odofuse.errors import FusionError
from odofuse.fusion.inputs import vo_in_imu
from odofuse.fusion.joint import JointEpoch, JointParams, make_filter

__all__ = ["OnlineFusion"]


class OnlineFusion:
    """Causal joint ESKF fed one sample at a time (see the module docstring).

    Parameters
    ----------
    init : initial state in the level frame (``p_level_m``, ``v_level_mps``,
        ``R_level_imu``; ``odofuse.core.imu.InitialState``).
    sigmas : ``{"vision" | "gps": SensorSigma-like}`` (``position_m``, ``orientation_rad``)
        for the sensors fused.
    params : the joint filter's settings (defaults if None).
    sensors : subset of {"imu", "vision", "gps"} (default: imu and gps).
    calib : rectified stereo calibration with ``T_cam0_imu``, needed with vision.
    vo, depth : ``odofuse.vision.vo.VoParams`` / ``odofuse.vision.depth.DepthParams`` of
        :meth:`add_stereo` (None: the pipeline's default, ``VoParams.klt_f2f()`` with
        ``DepthParams.ncc_sub()``).
    tol_s : largest time difference (s) between an epoch and the IMU sample / GPS fix it
        takes.
    """

    def __init__(self, init: Any, sigmas: Mapping[str, Any], params: JointParams | None = None,
                 sensors: Iterable[str] = ("imu", "gps"), calib: StereoCalib | None = None,
                 vo: Any = None, depth: Any = None, tol_s: float = 0.02) -> None:
        sensors = frozenset(sensors)
        bad = sensors - {"imu", "vision", "gps"}
        if bad:
            raise FusionError(f"OnlineFusion: unknown sensors {sorted(bad)}; use imu, vision, gps")
        self.params = params or JointParams()
        self.sensors = sensors
        self.use_vo = "vision" in sensors
        if self.use_vo and (calib is None or calib.T_cam0_imu is None):
            raise FusionError("OnlineFusion: vision needs calib with T_cam0_imu")
        self.calib = calib
        self.tol_s = float(tol_s)
        self.filter = make_filter(
            init, self.params, use_imu="imu" in sensors, use_vo=self.use_vo,
            use_gps="gps" in sensors, gps_sigma=sigmas.get("gps"), vo_sigma=sigmas.get("vision"),
            T_cam0_imu=None if calib is None else calib.T_cam0_imu, who="OnlineFusion")
        self._imu: tuple[float, np.ndarray, np.ndarray, bool] | None = None
        self._gps: tuple[float, np.ndarray] | None = None
        self._vo_cfg = (vo, depth)
        self._vo_state: tuple[Any, Any, np.ndarray | None] | None = None  # (det, feats, guess)
        self._t_last: float | None = None

    # -- samples -----------------------------------------------------------------------
    def add_gps(self, t_s: float, p_level_m: np.ndarray) -> None:
        """Buffer a GPS fix (level frame, m) for the epoch within ``tol_s`` of ``t_s``."""
        p = np.asarray(p_level_m, float)
        if p.shape != (3,):
            raise FusionError(f"OnlineFusion.add_gps: p_level_m must be (3,), got {p.shape}")
        self._gps = (float(t_s), p)

    def add_imu(self, t_s: float, accel_mps2: np.ndarray, gyro_radps: np.ndarray,
                filled: bool = False) -> JointEpoch | None:
        """An IMU sample (IMU frame; specific force with gravity, m/s^2; rate, rad/s).

        Without vision it is an epoch and its causal pose is returned; with vision it is
        buffered for the next frame (returns None). ``filled``: a record the logger
        filled in (no measurement).
        """
        f = np.asarray(accel_mps2, float)
        w = np.asarray(gyro_radps, float)
        if f.shape != (3,) or w.shape != (3,):
            raise FusionError("OnlineFusion.add_imu: accel_mps2 and gyro_radps must be (3,)")
        self._imu = (float(t_s), f, w, bool(filled))
        if self.use_vo:
            return None
        return self._epoch(float(t_s), None)

    def add_vo(self, t_s: float, T_prev_curr_cam0: np.ndarray | None) -> JointEpoch:
        """A stereo frame's VO result: pose of cam0 at ``t_s`` in cam0 at the previous
        frame (None: the first frame, or a failed pair). Returns the causal pose."""
        if not self.use_vo:
            raise FusionError("OnlineFusion.add_vo: vision is not among the sensors")
        T_rel = None
        if T_prev_curr_cam0 is not None:
            T_rel = vo_in_imu(np.asarray(T_prev_curr_cam0, float),
                              np.asarray(self.calib.T_cam0_imu, float))
        return self._epoch(float(t_s), T_rel)

    def add_stereo(self, t_s: float, left: np.ndarray, right: np.ndarray) -> JointEpoch:
        """A rectified stereo pair (uint8 images): VO against the previous pair, then the
        epoch. Returns the causal pose."""
        from odofuse.vision.depth import DepthParams
        from odofuse.vision.vo import VoParams, estimate_pair, frame_features

        if not self.use_vo:
            raise FusionError("OnlineFusion.add_stereo: vision is not among the sensors")
        vo, depth = self._vo_cfg
        vo = vo or VoParams.klt_f2f()
        depth = depth or DepthParams.ncc_sub()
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

    # -- the epoch ---------------------------------------------------------------------
    def _take(self, buf: tuple | None, t_s: float) -> tuple | None:
        return buf if buf is not None and abs(buf[0] - t_s) <= self.tol_s else None

    def _epoch(self, t_s: float, vo_T: np.ndarray | None) -> JointEpoch:
        if self._t_last is not None and not t_s > self._t_last:
            raise FusionError(f"OnlineFusion: epoch at {t_s} s is not after {self._t_last} s")
        imu = self._take(self._imu, t_s)
        gps = self._take(self._gps, t_s)
        self._gps = None if gps is not None else self._gps
        f = w = None
        filled = False
        if imu is not None:
            _, f, w, filled = imu
        skip_fix = bool(filled and self.params.skip_gapfilled_gps)
        ep = self.filter.step(t_s, f, w, filled and self.params.skip_gapfilled_imu,
                              vo_T if self.filter.n_frames > 0 else None,
                              None if gps is None else gps[1], skip_fix)
        self._t_last = t_s
        return ep
