"""Visual-inertial alignment: the initial roll, pitch and velocity from VO and the accelerometer.

Pure numpy: no files, no OpenCV, no Hydra.

A car that starts moving is levelled on GPS (:func:`odofuse.core.imu.align_in_motion`):
the accelerometer minus the acceleration the fixes show gives roll and pitch. With SPS
fixes (metres of noise) over a few seconds that acceleration, a second derivative, is known
to a few tenths of m/s^2, and the tilt to a degree or two. A filter that fuses VO corrects
the tilt within seconds, but the frames before then were written in the tilted frame: a
track scored from its first pose carries that tilt along the whole drive.

Stereo VO is metric and precise to centimetres a frame, so it shows the acceleration far
better than GPS. Let ``R_imu0_imuk`` be the gyro's attitudes chained from the first frame
(over a few seconds a gyro holds the attitude better than VO's rotations), ``q_k = R0
p_imu0_imuk`` VO's translations chained with them and turned into the level frame by the
attitude guess ``R0``, and ``d_k`` the displacement integrated from the accelerometer with
the attitudes ``R0 R_imu0_imuk`` and zero initial velocity. An attitude error ``R_true =
exp(dtheta) R0`` rotates both the same way, except for gravity, so that

    q_k - d_k = v0 (t_k - t_0) + 0.5 c (t_k - t_0)^2,    c = g (dtheta_y, -dtheta_x, 0)

(level frame, m, s; ``g`` the gravity magnitude). A least-squares fit over the first frames
gives ``v0`` (the initial velocity) and ``c`` (the tilt). It is fitted over each step's mean,
``(r_k - r_{k-1}) / dt_k``: VO's step errors are nearly white, so its chained positions
walk. The attitude is corrected and the fit repeated until the correction vanishes. The
heading (``dtheta_z``) is not observable this way and stays the guess's. A constant
accelerometer bias looks like a tilt here as everywhere else; the filter's bias prior is
left to it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from odofuse.core.geometry import chain_relative, make_T, so3_exp
from odofuse.core.imu import InitialState

__all__ = ["VoAlignment", "align_with_vo"]


@dataclass(frozen=True)
class VoAlignment:
    """The result of :func:`align_with_vo`.

    Attributes
    ----------
    init : the initial state with the aligned attitude and velocity (the guess's position
        and heading) and the roll/pitch std it was asked to state.
    tilt_rad : (2,) the roll/pitch correction applied, ``(dtheta_x, dtheta_y)`` in the level
        frame (rad).
    frames : frames the fit used (0: no alignment; ``init`` is the guess).
    window_s : seconds the fit spanned.
    """

    init: InitialState
    tilt_rad: np.ndarray
    frames: int
    window_s: float


def _gyro_steps(t_s: np.ndarray, gyro_radps: np.ndarray, end_weight: float) -> np.ndarray:
    """(n-1, 3, 3) rotations over each frame interval from the gyro: the rate
    ``w (1 - a) + w_end a`` held over the interval (``a = end_weight``)."""
    w = (1.0 - end_weight) * gyro_radps[:-1] + end_weight * gyro_radps[1:]
    return so3_exp(w * np.diff(t_s)[:, None])


def _fit(t_s: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(v0, c)``, each (3,), of ``r(t) = r0 + v0 t + 0.5 c t^2`` per axis, fitted over the
    steps' means ``(r_k - r_{k-1}) / dt_k = v0 + c (t_k + t_{k-1}) / 2``."""
    dt = np.diff(t_s)
    y = np.diff(r, axis=0) / dt[:, None]
    A = np.column_stack([np.ones_like(dt), 0.5 * (t_s[1:] + t_s[:-1])])
    coef, *_ = np.linalg.lstsq(A, y, rcond=None)
    return coef[0], coef[1]


def align_with_vo(
    init: InitialState, t_s: np.ndarray, accel_mps2: np.ndarray, gyro_radps: np.ndarray,
    T_imuprev_imucurr: np.ndarray, vo_failed: np.ndarray | None, window_s: float,
    gravity_mps2: float, gyro_end_weight: float = 1.0,
    rollpitch_sigma_rad: float | None = None, min_frames: int = 10, iterations: int = 5,
) -> VoAlignment:
    """Roll, pitch and velocity of ``init`` from VO and the accelerometer (module docstring).

    Parameters
    ----------
    init : the guess (level frame): its position and heading are kept.
    t_s : (N,) frame times (s). accel_mps2 : (N, 3) specific force at the frames (IMU frame,
        gravity included, bias removed). gyro_radps : (N, 3) angular rate at the frames (IMU
        frame, bias removed): its rotations chain VO's translations and turn the specific
        force (over a few seconds a gyro holds the attitude better than VO's rotations).
        T_imuprev_imucurr : (N-1, 4, 4) VO motion of the IMU between
        frames. vo_failed : (N-1,) bool, True where a VO step failed, or None.
    window_s : seconds from the first frame the fit reads (0: no alignment).
    gravity_mps2 : gravity magnitude (m/s^2). gyro_end_weight : the end sample's weight in
        each interval's rate (1: KITTI's synced rates, means over the interval before the
        record; decision 0005).
    rollpitch_sigma_rad : the std of the aligned roll and pitch (rad) the aligned state
        states (``InitialState.rollpitch_sigma_rad``), or None (not stated).
    min_frames : fewest frames (first included) before the first failed VO step or a
        non-finite sample that the fit needs; with fewer ``init`` is returned unchanged.
    iterations : attitude corrections at most (stops earlier below 1e-7 rad).

    Returns
    -------
    :class:`VoAlignment`.
    """
    t = np.asarray(t_s, float)
    n = int(np.searchsorted(t, t[0] + window_s, side="right")) if window_s > 0 else 0
    n = min(n, len(T_imuprev_imucurr) + 1)
    if vo_failed is not None and np.any(vo_failed[: max(n - 1, 0)]):
        n = int(np.argmax(vo_failed[: n - 1])) + 1  # frames before the first failed step
    f = np.asarray(accel_mps2, float)[:n]
    w = np.asarray(gyro_radps, float)[:n]
    T = np.asarray(T_imuprev_imucurr, float)[: max(n - 1, 0)]
    if n < min_frames or not (np.all(np.isfinite(f)) and np.all(np.isfinite(w))
                              and np.all(np.isfinite(T))):
        return VoAlignment(init, np.zeros(2), 0, 0.0)
    # VO's translations chained with the gyro's step rotations: T_imu0_imuk
    T_rel = chain_relative(make_T(_gyro_steps(t[:n], w, gyro_end_weight), T[:, :3, 3]))
    R_rel, p_rel = T_rel[:, :3, :3], T_rel[:, :3, 3]
    tk = t[:n] - t[0]
    dt = np.diff(tk)
    g = np.array([0.0, 0.0, -gravity_mps2])
    R0 = np.asarray(init.R_level_imu, float)
    total = np.zeros(3)
    v0 = np.asarray(init.v_level_mps, float)
    for _ in range(iterations):
        R = R0 @ R_rel
        a = np.einsum("nij,nj->ni", R, f) + g
        a_mid = 0.5 * (a[1:] + a[:-1])  # the trapezoid over each interval
        v = np.concatenate([np.zeros((1, 3)), np.cumsum(a_mid * dt[:, None], axis=0)])
        d = np.concatenate([np.zeros((1, 3)), np.cumsum(
            v[:-1] * dt[:, None] + 0.5 * a_mid * dt[:, None] ** 2, axis=0)])
        q = np.einsum("ij,nj->ni", R0, p_rel)
        v0, c = _fit(tk, q - d)
        dtheta = np.array([-c[1] / gravity_mps2, c[0] / gravity_mps2, 0.0])
        R0 = so3_exp(dtheta) @ R0
        total += dtheta
        if np.linalg.norm(dtheta) < 1e-7:
            break
    aligned = replace(init, R_level_imu=R0, v_level_mps=v0,
                      rollpitch_sigma_rad=rollpitch_sigma_rad,
                      detail=(init.detail + "; " if init.detail else "")
                      + f"roll/pitch and velocity from VO + accelerometer over {n} frames")
    return VoAlignment(aligned, total[:2], n, float(tk[-1]))
