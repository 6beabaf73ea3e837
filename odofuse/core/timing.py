"""Time association: the one rule odofuse uses to pair samples of two clocks.

:func:`associate` pairs each query time with the nearest reference time (as evo's
``sync.matching_time_indices``), with one tie rule everywhere: the earlier reference wins a
tie; a pair needs ``|t_query - t_ref| <= max_diff_s``; pairs are one-to-one, and when two
queries would take the same reference the earlier query keeps it. The metrics (estimate vs
ground truth), the sigma calibration, the GPS-on-frame-clock alignment of the estimators and
the joint filter's fix lookup all call it.
"""

from __future__ import annotations

import numpy as np

__all__ = ["associate"]


def associate(t_query_s: np.ndarray, t_ref_s: np.ndarray,
              max_diff_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs ``(i_query, i_ref)`` of nearest timestamps within ``max_diff_s``.

    Parameters
    ----------
    t_query_s : (N,) non-decreasing times (s). t_ref_s : (M,) non-decreasing times (s).
    max_diff_s : largest accepted time difference (s), inclusive.

    Returns
    -------
    ``(i_query, i_ref)``: (K,) int arrays, increasing in both, K <= min(N, M).
    """
    tq = np.asarray(t_query_s, dtype=float)
    tr = np.asarray(t_ref_s, dtype=float)
    if len(tq) == 0 or len(tr) == 0:
        return np.zeros(0, int), np.zeros(0, int)
    j = np.searchsorted(tr, tq, side="left")  # tr[j-1] < tq <= tr[j]
    lo = np.clip(j - 1, 0, len(tr) - 1)
    hi = np.clip(j, 0, len(tr) - 1)
    d_lo = np.abs(tq - tr[lo])
    d_hi = np.abs(tr[hi] - tq)
    nearest = np.where(d_lo <= d_hi, lo, hi)  # a tie goes to the earlier reference
    ok = np.minimum(d_lo, d_hi) <= max_diff_s
    i_query = np.flatnonzero(ok)
    i_ref = nearest[ok]
    _, first = np.unique(i_ref, return_index=True)  # one-to-one: the earlier query keeps it
    keep = np.sort(first)
    return i_query[keep], i_ref[keep]
