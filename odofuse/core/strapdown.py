"""Strapdown integration of IMU samples (thesis ch. 4).

Pure numpy: no files, no OpenCV, no Hydra.

Frames: body ``"imu"`` (x forward, y left, z up; the accelerometer measures the specific
force ``f = R_level_imu^T (a_level + g e_up) + b_a``, +9.81 m/s^2 on z at rest) and the
navigation frame ``"level"`` (ENU axes); see :mod:`odofuse.core.imu`.

Integration (``imu.integration``)
---------------------------------
Between samples ``k`` and ``k+1`` (``dt_k = t_{k+1} - t_k``, the real time step, not a fixed
0.1 s):

* attitude: ``R_{k+1} = R_k exp(0.5 (w_k + w_{k+1}) dt_k - b_g dt_k)`` (body rates, SO(3)
  exponential, trapezoid on the rates). The trapezoid is one logged record's: samples that
  average n records (``ImuSamples.records_per_sample``) weigh the end sample ``1 - 0.5 / n``,
  so the attitude lags the rates by half a record at every ``dataset.step``;
* acceleration in the level frame: ``a_k = R_k (f_k - b_a) - g e_up`` (the attitude rotates
  the specific force, then gravity is removed in the level frame);
* velocity: ``v_{k+1} = v_k + 0.5 (a_k + a_{k+1}) dt_k`` (thesis);
* position: ``"trapezoid"`` (default) ``p_{k+1} = p_k + 0.5 (v_k + v_{k+1}) dt_k``, exact for
  constant acceleration; ``"thesis"`` ``p_{k+1} = p_k + v_{k+1} dt_k`` as in
  thesis ch. 4 (biased by ``0.5 a dt^2`` per step).
"""

from __future__ import annotations

import numpy as np

from odofuse.core.checks import require
from odofuse.core.geometry import so3_exp

__all__ = ["INTEGRATIONS", "integrate_imu", "record_end_weight"]

INTEGRATIONS: tuple[str, ...] = ("trapezoid", "thesis")
"""The position schemes of ``imu.integration`` (module docstring)."""

_E_UP = np.array([0.0, 0.0, 1.0])


def record_end_weight(end_weight: float, records_per_sample: int) -> float:
    """The end-sample weight over a sample that averages ``records_per_sample`` = n logged
    records, for a rule of ``end_weight`` = w over one record: ``1 - (1 - w) / n``. The
    rates then lag by ``1 - w`` records in seconds whatever n is (w = 1, the end sample,
    stays 1). Used by the strapdown's trapezoid (w = 0.5) and the joint filter's gyro."""
    return 1.0 - (1.0 - float(end_weight)) / max(int(records_per_sample), 1)


def integrate_imu(
    t_s: np.ndarray,
    accel_mps2: np.ndarray,
    gyro_radps: np.ndarray,
    R_level_imu0: np.ndarray,
    v_level_mps0: np.ndarray,
    p_level_m0: np.ndarray,
    gravity_mps2: float = 9.81,
    integration: str = "trapezoid",
    records_per_sample: int = 1,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Strapdown integration of bias-corrected samples (module docstring).

    Parameters
    ----------
    t_s : (N,) seconds. accel_mps2 : (N, 3) specific force, IMU frame, biases removed.
    gyro_radps : (N, 3) body rates, biases removed.
    R_level_imu0, v_level_mps0, p_level_m0 : state at ``t_s[0]``.
    records_per_sample : how many logged records each sample averages (module docstring).

    Returns
    -------
    R_level_imu (N, 3, 3), v_level_mps (N, 3), p_level_m (N, 3).
    """
    require(integration in INTEGRATIONS, f"imu.integration: must be one of "
            f"{', '.join(INTEGRATIONS)}, got {integration!r}")
    t = np.asarray(t_s, dtype=float)
    f = np.asarray(accel_mps2, dtype=float)
    w = np.asarray(gyro_radps, dtype=float)
    dt = np.diff(t)
    w_end = record_end_weight(0.5, records_per_sample)
    dR = so3_exp(((1.0 - w_end) * w[:-1] + w_end * w[1:]) * dt[:, None])
    R = np.empty((len(t), 3, 3))
    R[0] = R_level_imu0
    for k in range(len(dt)):
        R[k + 1] = R[k] @ dR[k]
    a = np.einsum("nij,nj->ni", R, f) - gravity_mps2 * _E_UP
    dv = 0.5 * (a[:-1] + a[1:]) * dt[:, None]
    v = np.concatenate([np.zeros((1, 3)), np.cumsum(dv, axis=0)]) + v_level_mps0
    if integration == "trapezoid":
        dp = 0.5 * (v[:-1] + v[1:]) * dt[:, None]
    else:
        dp = v[1:] * dt[:, None]
    p = np.concatenate([np.zeros((1, 3)), np.cumsum(dp, axis=0)]) + p_level_m0
    return R, v, p
