"""The IMU of a frame selection: each selected frame's IMU sample from all the records
between the frames (``dataset.step`` > 1 on a KITTI-style log, a bag's IMU on a camera's
clock; decision 0032)."""

from __future__ import annotations

import numpy as np

__all__ = ["centred_means", "frame_records", "interval_means"]

_GYRO_FIELDS, _ACCEL_FIELDS = np.r_[17:20], np.r_[11:14]
"""Columns of an OXTS record the IMU reads: wx, wy, wz (rad/s) and ax, ay, az (m/s^2)."""


def interval_means(x: np.ndarray, idx: np.ndarray, real: np.ndarray | None = None
                   ) -> np.ndarray:
    """Each selected sample replaced by the mean of the samples since the previous selected
    one: row ``k`` is the mean of ``x[idx[k-1] + 1 : idx[k] + 1]``, row 0 is ``x[idx[0]]``.

    For rates that stand for the interval before them (a synced OXTS record's, decision
    0005): a frame ``dataset.step`` records after the previous one gets the mean rate over
    its whole interval, which the gyro's end sample integrates exactly. With every sample
    selected the result is ``x[idx]``.

    Parameters
    ----------
    x : (M, D) samples in time order.
    idx : (N,) strictly increasing indices of the selected samples.
    real : (M,) bool, samples that measured something (False: filled in by a logger); they
        alone enter a mean, and a row with none keeps ``x[idx[k]]``. None: all.

    Returns
    -------
    (N, D) array.
    """
    idx, ok, out = _start(x, idx, real)
    for k in range(1, len(idx)):
        span = np.arange(idx[k - 1] + 1, idx[k] + 1)
        use = span[ok[span]]
        if len(use):
            out[k] = x[use].mean(axis=0)
    return out


def centred_means(x: np.ndarray, idx: np.ndarray, real: np.ndarray | None = None
                  ) -> np.ndarray:
    """Each selected sample replaced by the mean of the samples around it, halfway to the
    selected samples on either side.

    For instantaneous samples (a synced OXTS record's accelerations, decision 0005): sample
    ``i`` stands for ``[i - 1/2, i + 1/2]`` (in samples), and row ``k`` weighs it by its
    overlap with ``[idx[k] - h, idx[k] + h]``, ``h`` half the smaller gap to the selected
    samples on either side; the first and last rows keep their own sample. The window is
    centred on the frame, so the trapezoid over the frames integrates the means without a
    lag. With every sample selected the result is ``x[idx]``.

    Parameters
    ----------
    x : (M, D) samples in time order.
    idx : (N,) strictly increasing indices of the selected samples.
    real : (M,) bool, as :func:`interval_means`'s: a row with no real sample in its window
        keeps ``x[idx[k]]``. None: all.

    Returns
    -------
    (N, D) array.
    """
    idx, ok, out = _start(x, idx, real)
    gap = np.diff(idx)
    for k in range(1, len(idx) - 1):
        j, h = idx[k], 0.5 * min(gap[k - 1], gap[k])
        i = np.arange(j - int(np.ceil(h - 0.5)), j + int(np.ceil(h - 0.5)) + 1)
        w = np.clip(np.minimum(i + 0.5, j + h) - np.maximum(i - 0.5, j - h), 0.0, None) * ok[i]
        if w.sum() > 0:
            out[k] = w @ x[i] / w.sum()
    return out


def frame_records(rec: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """(N, 30) OXTS records of the selected frames ``idx`` (increasing indices into the
    (M, 30) ``rec``): ``rec[idx]`` whose rates wx..wz are the :func:`interval_means` over
    the records since the previous frame, and whose accelerations ax..az are the
    :func:`centred_means` around the frame, the records the logger filled in (a mode < 0)
    left out.

    With ``dataset.step`` > 1 the records between the frames measured the motion in
    between; a frame's own record alone covers 0.1 s of it. With ``step`` 1 this is
    ``rec[idx]``.
    """
    out = rec[idx].copy()
    real = ~np.any(rec[:, 27:30] < 0, axis=1)
    out[:, _GYRO_FIELDS] = interval_means(rec[:, _GYRO_FIELDS], idx, real)
    out[:, _ACCEL_FIELDS] = centred_means(rec[:, _ACCEL_FIELDS], idx, real)
    return out


def _start(x: np.ndarray, idx: np.ndarray, real: np.ndarray | None
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(idx as ints, the real-sample mask, x[idx] as floats)`` that both means start from."""
    idx = np.asarray(idx, dtype=int)
    ok = np.ones(len(x), bool) if real is None else np.asarray(real, bool)
    return idx, ok, np.array(x[idx], dtype=float)
