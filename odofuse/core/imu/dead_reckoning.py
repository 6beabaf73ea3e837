"""The IMU step: filled samples held, rest and biases, initial state, dead reckoning, mounting.

Pure numpy: no files, no OpenCV, no Hydra.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from odofuse.core.geometry import make_T, rot_z
from odofuse.core.imu.alignment import initial_fixes, initial_state
from odofuse.core.imu.gps_motion import (
    gps_course_start_s,
    gps_heading,
    gps_noise_m,
    gps_speed_over,
)
from odofuse.core.imu.params import ImuParams
from odofuse.core.imu.rest import (
    bias_noise,
    detect_rest_interval,
    estimate_bias,
    level_attitude,
    rest_interval_from_seconds,
)
from odofuse.core.imu.state import ImuBias, InitialState, integrate_from
from odofuse.core.mounting import Mounting, estimate_mounting, given_mounting
from odofuse.core.noise import chi2_quantile
from odofuse.core.types import GpsFixes, ImuSamples, Trajectory
from odofuse.errors import FusionError, MissingDataError

__all__ = ["DeadReckoning", "causal_start_fixes", "hold_filled_samples", "run_dead_reckoning",
           "imu_mounting"]


@dataclass(frozen=True)
class DeadReckoning:
    """Result of :func:`run_dead_reckoning`.

    Attributes
    ----------
    trajectory : ``T_level_imu`` track, one pose per IMU sample.
    v_level_mps : (N, 3) velocity in the level frame (m/s).
    init : the initial state used.
    accel_bias_mps2, gyro_bias_radps : (3,) biases subtracted.
    rest : ``(i0, i1)`` sample range used as rest (``i1`` exclusive), or ``None``.
    bias_detail : how the biases were obtained.
    mounting : the IMU's rotation in the car frame the samples were turned into
        (:func:`imu_mounting`), or None when not stated.
    bias_rest_s : seconds of rest the biases were averaged over; 0: not measured (zero).
    bias_sigma : std of the accelerometer (m/s^2) and gyro (rad/s) bias as measured, the
        largest per axis (:func:`~odofuse.core.imu.rest.bias_noise`); 0 where it is zero.
    """

    trajectory: Trajectory
    v_level_mps: np.ndarray
    init: InitialState
    accel_bias_mps2: np.ndarray
    gyro_bias_radps: np.ndarray
    rest: tuple[int, int] | None = field(default=None)
    bias_detail: str = ""
    mounting: Mounting | None = None

    bias_rest_s: float = 0.0
    bias_sigma: tuple[float, float] = (0.0, 0.0)

    def bias(self) -> ImuBias:
        """The biases subtracted, with the seconds of rest they were measured over
        (:attr:`bias_rest_s`, 0 where no rest interval gave them) and their stds."""
        return ImuBias(self.accel_bias_mps2, self.gyro_bias_radps, self.bias_rest_s,
                       *self.bias_sigma)


def hold_filled_samples(imu: ImuSamples, filled: np.ndarray) -> ImuSamples:
    """Samples with every filled-in record replaced by the nearest real one.

    A logger that lost packets and filled the records in (KITTI OXTS modes ``-1``) leaves
    readings that measure nothing; dead reckoning over them would integrate made-up turns
    and accelerations (records 0-11 of KITTI 2011_09_30_drive_0020: 28 mrad of yaw). Each
    filled sample takes the readings of the last real sample before it, or of the first
    one after it at the start of the drive: constant motion across the gap.

    Parameters
    ----------
    imu : (N,) samples (IMU frame, m/s^2 and rad/s). filled : (N,) bool.

    Raises
    ------
    ValueError : ``filled`` has the wrong shape, or every sample is filled.
    """
    filled = np.asarray(filled, dtype=bool)
    if filled.shape != (len(imu),):
        raise FusionError(f"hold_filled_samples: filled has shape {filled.shape}, expected "
                          f"({len(imu)},)")
    if not filled.any():
        return imu
    if filled.all():
        raise MissingDataError("hold_filled_samples: every IMU record is filled in by the "
                               "logger (no real sample)")
    idx = np.where(filled, -1, np.arange(len(imu)))
    prev = np.maximum.accumulate(idx)
    first_real = int(np.argmax(~filled))
    src = np.where(prev < 0, first_real, prev)
    return ImuSamples(t_s=imu.t_s, accel_mps2=imu.accel_mps2[src].copy(),
                      gyro_radps=imu.gyro_radps[src].copy(),
                      records_per_sample=imu.records_per_sample)


def _rest_and_bias(
    imu: ImuSamples, params: ImuParams, gps: GpsFixes | None
) -> tuple[tuple[int, int] | None, ImuBias, str]:
    """Rest interval, the biases (with the rest seconds and the std of each kept bias; 0
    where a bias is zero), and how they were obtained."""
    rest: tuple[int, int] | None
    if params.rest_s is not None:
        rest = rest_interval_from_seconds(imu, params.rest_s)
        how = f"rest: first {params.rest_s} s (configured)"
    else:
        rest = detect_rest_interval(
            imu, params.rest_window_s, params.rest_accel_std_mps2, params.rest_gyro_std_radps,
            params.rest_gyro_max_radps, params.rest_min_s)
        how = "rest: none detected" if rest is None else (
            f"rest: detected, {imu.t_s[rest[1] - 1] - imu.t_s[0]:.2f} s")
        if rest is not None and gps is not None and len(gps) > 0:
            speed = gps_speed_over(gps, imu.t_s[rest[0]], imu.t_s[rest[1] - 1])
            if speed > params.rest_max_gps_speed_mps:
                rest, how = None, f"rest: rejected, GPS speed {speed:.1f} m/s"
    if params.bias == "none" or rest is None:
        why = "bias=none" if params.bias == "none" else "no rest interval"
        return rest, ImuBias(np.zeros(3), np.zeros(3)), f"{how}; biases zero ({why})"
    b_a, b_g, _ = estimate_bias(imu, rest[0], rest[1], params.gravity_mps2, params.level)
    d2_a, d2_g, sig_a, sig_g = bias_noise(imu, rest[0], rest[1], b_a, b_g, params.level)
    rest_s = float(imu.t_s[rest[1] - 1] - imu.t_s[rest[0]])
    prob = params.bias_test_prob
    if prob is None:
        return (rest, ImuBias(b_a, b_g, rest_s, sig_a, sig_g),
                f"{how}; biases from the rest interval")
    # prob = 1: no bias is beyond its noise (chi2_quantile takes prob < 1)
    keep_a = prob < 1.0 and d2_a > chi2_quantile(prob, 1 if params.level else 3)
    keep_g = prob < 1.0 and d2_g > chi2_quantile(prob, 3)
    said = [f"{name} bias {'kept' if keep else 'zero'} (d2 {d2:.1f})"
            for name, keep, d2 in (("accel", keep_a, d2_a), ("gyro", keep_g, d2_g))]
    bias = ImuBias(b_a if keep_a else np.zeros(3), b_g if keep_g else np.zeros(3), rest_s,
                   sig_a if keep_a else 0.0, sig_g if keep_g else 0.0)
    return rest, bias, f"{how}; rest biases tested against their noise: " + ", ".join(said)


def causal_start_fixes(imu: ImuSamples, gps: GpsFixes, params: ImuParams) -> GpsFixes:
    """The fixes a causal track's initial state is made from: those up to
    ``params.align_window_s`` after the first fix whose course over ground means something
    (:func:`~odofuse.core.imu.gps_course_start_s`; a car that stands or creeps at the start
    shows no heading before it), or the first ``params.align_window_s`` of them where none
    does (:func:`~odofuse.core.imu.initial_fixes`)."""
    after = gps.slice(gps.t_s >= imu.t_s[0] - 1e-9) if len(gps) else gps
    t_course = gps_course_start_s(after, params)
    if t_course is None:
        return initial_fixes(imu, gps, params.align_window_s)
    keep = gps.t_s <= t_course + params.align_window_s + 1e-9
    return gps if bool(keep.all()) else gps.slice(keep)


def run_dead_reckoning(
    imu: ImuSamples,
    params: ImuParams,
    gps: GpsFixes | None = None,
    ground_truth: Trajectory | None = None,
    v_enu_mps: np.ndarray | None = None,
    fuses_gps: bool = False,
    after_course: bool = False,
) -> DeadReckoning:
    """The IMU step: rest detection, biases, initial state, dead reckoning.

    ``bias="rest"`` with no rest interval (a drive that starts in motion) falls back to zero
    biases; :attr:`DeadReckoning.bias_detail` says so. Ground truth is used only when
    ``params.init_source == "ground_truth"``.

    ``fuses_gps``: False (IMU alone, and the models without GPS) sees only the fixes of the
    first ``params.align_window_s`` seconds (:func:`~odofuse.core.imu.initial_fixes`); True,
    for the models that fuse GPS, every fix, with the alignment fitting
    ``params.fused_align_window_s`` of them. ``after_course`` (with ``fuses_gps`` False):
    the fixes of the first ``params.align_window_s`` seconds after the first that shows a
    course (:func:`causal_start_fixes`; the causal track of a model with GPS starts from
    it, decision 0033).
    """
    if gps is not None and len(gps):
        if fuses_gps:
            params = params.for_gps_models()
        elif after_course:
            gps = causal_start_fixes(imu, gps, params)
        else:
            gps = initial_fixes(imu, gps, params.align_window_s)
    rest, bias, bias_detail = _rest_and_bias(imu, params, gps)
    b_a, b_g = bias.accel_mps2.copy(), bias.gyro_radps.copy()
    use_gt = params.init_source == "ground_truth"
    init = initial_state(
        imu, params, gps=gps, ground_truth=ground_truth if use_gt else None,
        v_enu_mps=v_enu_mps if use_gt else None, rest=rest,
        accel_bias_mps2=b_a, gyro_bias_radps=b_g)
    R, v, p = integrate_from(imu, init, b_a, b_g, params)
    traj = Trajectory(imu.t_s, make_T(R, p), world="level", body="imu")
    v.setflags(write=False)
    return DeadReckoning(traj, v, init, b_a, b_g, rest, bias_detail, bias_rest_s=bias.rest_s,
                         bias_sigma=(bias.accel_sigma_mps2, bias.gyro_sigma_radps))


def imu_mounting(imu: ImuSamples, params: ImuParams, gps: GpsFixes | None = None) -> Mounting:
    """The IMU's rotation in the car frame (``params.mounting``).

    ``"given"``: ``params.mount_rpy_deg``. ``"estimate"``: rest interval and biases of the
    samples as they are, roll/pitch levelling and a course heading as the first guess, then
    :func:`odofuse.core.mounting.estimate_mounting` (the IMU's heading is fitted to the
    accelerations the GPS track shows, so the guess's assumption of no mounting yaw does
    not stay in the result).

    Raises
    ------
    MissingDataError : ``"estimate"`` without GPS fixes, or with too few of them.
    """
    if params.mounting == "given":
        return given_mounting(params.mount_rpy_deg)
    if gps is None or len(gps) < 8:
        raise MissingDataError("imu.mounting=estimate needs GPS fixes (the sensor set needs "
                               "gps, or set imu.mounting=given)")
    rest, bias, _ = _rest_and_bias(imu, params, gps)
    b_a, b_g = bias.accel_mps2.copy(), bias.gyro_radps.copy()
    at_rest = rest is not None and rest[0] == 0
    if at_rest:
        assert rest is not None  # at_rest says so
        f = imu.accel_mps2[rest[0]:rest[1]].mean(axis=0) - b_a
    else:
        n = max(1, int(np.searchsorted(imu.t_s - imu.t_s[0], params.level_window_s, "right")))
        f = imu.accel_mps2[:n].mean(axis=0) - b_a
    R_lev = level_attitude(f)
    zero = InitialState(np.zeros(3), np.zeros(3), R_lev, "gps")
    R_rel, _, _ = integrate_from(imu, zero, b_a, b_g, params)
    yaw0, _, _, _ = gps_heading(imu, gps, R_rel, params)
    sigma = gps_noise_m(gps)
    return estimate_mounting(
        imu, gps, rest, b_a, b_g, sigma if np.isfinite(sigma) else 1.0,
        params.mount_window_s, params.mount_min_speed_mps, params.gravity_mps2,
        rot_z(yaw0)[0] @ R_lev)
