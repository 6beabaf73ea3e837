"""Finite-difference Jacobians of the joint filter's measurement models, for the tests that
check the analytic ones."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from odofuse.fusion.eskf import EskfState, boxplus


def numeric_jacobian(kf: EskfState, residual: Callable[[EskfState], np.ndarray],
                     eps: float = 1e-6) -> np.ndarray:
    """``H = -d r / d dx`` of ``residual(kf)`` by forward differences in the error state
    (``r = z - h``, so ``H = dh/dx``); ``kf``'s nominal state is restored."""
    r0, x0 = residual(kf), kf.nominal()
    H = np.zeros((len(r0), kf.n))
    for i in range(kf.n):
        dx = np.zeros(kf.n)
        dx[i] = eps
        kf.set_nominal(boxplus(x0, dx))
        H[:, i] = -(residual(kf) - r0) / eps
    kf.set_nominal(x0)
    return H
