"""Cross-covariances of a Kalman filter's errors at two frames, from what it recorded.

A track anchored on one of its own poses (a relative track scored from its first pose) has
the error ``e_k - e_a``, whose covariance needs ``Cov(e_k, e_a)``, which a filter does not
carry. It follows from the recorded pass (the same records as the RTS smoother,
:func:`odofuse.fusion.smoother.rts_smoother`): posteriors ``P_f[k]``, predictions
``P_p[k] = F[k] P_f[k-1] F[k]^T + Q[k]`` and transitions ``F[k]``.

- Filtered (causal): the updates of frame k map the predicted error to the posterior one by
  ``A_k = prod (I - K H)``, and with optimal gains ``P_f[k] = A_k P_p[k]``, so
  ``A_k = P_f[k] P_p[k]^-1`` and ``Cov(e_k, e_a) = A_k F[k] Cov(e_{k-1}, e_a)``, starting
  from ``P_f[a]``.
- Smoothed: ``Cov(e_a, e_k) = G_a G_{a+1} ... G_{k-1} P_s[k]`` with the smoother gains
  ``G_j = P_f[j] F[j+1]^T P_p[j+1]^-1`` (Rauch, Tung and Striebel 1965; Shumway and Stoffer,
  "Time Series Analysis", property 6.3).

States with no predicted variance (fixed ones) carry none and are left out of the solves,
as in the smoother. Pure numpy.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["filtered_cross_covariance", "smoothed_cross_covariance"]


def _solve_active(Pp: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(act, Pp[act, act]^-1 B[act])``: the states with predicted variance, least squares."""
    act = np.diag(Pp) > 0.0
    if not act.any():
        return act, np.zeros((0, B.shape[1]))
    return act, np.linalg.lstsq(Pp[np.ix_(act, act)], B[act], rcond=1e-14)[0]


def filtered_cross_covariance(P_f: Sequence[np.ndarray], P_p: Sequence[np.ndarray],
                              F: Sequence[np.ndarray], idx: np.ndarray | Sequence[int],
                              anchor: int = 0) -> np.ndarray:
    """(N, m, m) ``Cov(e_k[idx], e_anchor[idx])`` of the forward filter's errors.

    Parameters
    ----------
    P_f : (N,) (n, n) posteriors. P_p, F : (N,) (n, n) predictions to frame k and their
        transitions (entry 0 unused). idx : the m error-state indexes kept.
    anchor : the frame whose errors are correlated with (frames before it: NaN).

    Returns
    -------
    Entry k is ``Cov(e_k, e_anchor)`` restricted to ``idx`` on both sides; entry
    ``anchor`` is ``P_f[anchor][idx, idx]``.
    """
    idx = np.asarray(idx, int)
    n_frames = len(P_f)
    out = np.full((n_frames, len(idx), len(idx)), np.nan)
    X = np.asarray(P_f[anchor], float)[:, idx]  # Cov(e_k, e_anchor[idx]), (n, m)
    out[anchor] = X[idx]
    for k in range(anchor + 1, n_frames):
        FX = np.asarray(F[k], float) @ X
        act, sol = _solve_active(np.asarray(P_p[k], float), FX)
        X = np.asarray(P_f[k], float)[:, act] @ sol
        out[k] = X[idx]
    return out


def smoothed_cross_covariance(P_f: Sequence[np.ndarray], P_p: Sequence[np.ndarray],
                              F: Sequence[np.ndarray], P_s: Sequence[np.ndarray],
                              idx: np.ndarray | Sequence[int], anchor: int = 0) -> np.ndarray:
    """(N, m, m) ``Cov(e_k[idx], e_anchor[idx])`` of the RTS-smoothed errors.

    Parameters
    ----------
    P_f, P_p, F : the forward pass (:func:`filtered_cross_covariance`). P_s : (N,) (n, n)
        smoothed covariances. idx : the m error-state indexes kept. anchor : the frame
        (frames before it: NaN).
    """
    idx = np.asarray(idx, int)
    n_frames = len(P_f)
    out = np.full((n_frames, len(idx), len(idx)), np.nan)
    Z = np.eye(np.asarray(P_f[anchor]).shape[0])[idx]  # rows idx of G_a ... G_{k-1}, (m, n)
    for k in range(anchor, n_frames):
        if k > anchor:
            Pp = np.asarray(P_p[k], float)
            C = np.asarray(P_f[k - 1], float) @ np.asarray(F[k], float).T
            act, sol = _solve_active(Pp, C.T)  # G^T on the active columns of G
            G = np.zeros_like(C)
            G[:, act] = sol.T
            Z = Z @ G
        out[k] = (Z @ np.asarray(P_s[k], float)[:, idx]).T
    return out
