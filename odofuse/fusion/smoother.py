"""Rauch-Tung-Striebel smoothing of a Kalman filter's output, linear or error-state.

:func:`rts_smoother` takes what the forward filter recorded: the posteriors ``x_f[k],
P_f[k]`` (after frame k's updates), and the predictions ``x_p[k], P_p[k]`` to frame k with
their transitions ``F[k]`` (k >= 1). On a linear model with ``x_p[k] = F[k] x_f[k-1]`` and
``P_p[k] = F[k] P_f[k-1] F[k]^T + Q[k]`` it equals filterpy's
``KalmanFilter.rts_smoother(Xs, Ps, Fs, Qs)`` (a test checks it). For an error-state filter
the states are nominal states and ``boxminus``/``boxplus`` map between them and error
vectors (``odofuse.fusion.eskf``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

__all__ = ["rts_smoother"]


def _minus(a: Any, b: Any) -> np.ndarray:
    return np.asarray(a, float) - np.asarray(b, float)


def _plus(x: Any, dx: np.ndarray) -> Any:
    return np.asarray(x, float) + dx


def rts_smoother(
    x_f: Sequence[Any], P_f: Sequence[np.ndarray], x_p: Sequence[Any],
    P_p: Sequence[np.ndarray], F: Sequence[np.ndarray],
    boxminus: Callable[[Any, Any], np.ndarray] = _minus,
    boxplus: Callable[[Any, np.ndarray], Any] = _plus,
) -> tuple[list[Any], list[np.ndarray]]:
    """Smoothed states and covariances, backwards from the last frame.

    Parameters
    ----------
    x_f, P_f : (N,) filtered states and (N,) (n, n) covariances.
    x_p, P_p, F : (N,) predicted states, covariances and (n, n) transitions; entry k
        predicts frame k from frame k-1 (entry 0 is unused).
    boxminus : ``(a, b) -> (n,)`` error with ``a = b (+) dx`` (default: ``a - b``).
    boxplus : ``(x, dx) -> x (+) dx`` (default: ``x + dx``).

    Returns
    -------
    ``(x_s, P_s)``: lists of N smoothed states and covariances. The gain
    ``G_k = P_f[k] F[k+1]^T P_p[k+1]^-1`` uses a least-squares solve on the states that
    carry predicted variance (a fixed, zero-variance state gets no correction).
    """
    n = len(x_f)
    x_s, P_s = list(x_f), [np.asarray(P, float) for P in P_f]
    if n == 0:
        return x_s, P_s
    dim = P_s[0].shape[0]
    for k in range(n - 2, -1, -1):
        Pp = np.asarray(P_p[k + 1], float)
        act = np.diag(Pp) > 0.0
        C = np.asarray(P_f[k], float) @ np.asarray(F[k + 1], float).T
        G = np.zeros((dim, dim))
        G[:, act] = np.linalg.lstsq(Pp[np.ix_(act, act)], C[:, act].T, rcond=1e-14)[0].T
        x_s[k] = boxplus(x_f[k], G @ boxminus(x_s[k + 1], x_p[k + 1]))
        P = np.asarray(P_f[k], float) + G @ (P_s[k + 1] - Pp) @ G.T
        P_s[k] = 0.5 * (P + P.T)
    return x_s, P_s
