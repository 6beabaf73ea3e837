"""Fixed-point smoothing of one pose of the joint filter: the estimate of the pose at a past
frame (the anchor) given every measurement since, carried beside the causal filter.

A track without an absolute sensor is scored after it is moved onto the truth at its anchor
pose, so what is scored at frame k is the relative pose ``A^-1 T_k``. A causal filter's own
track pairs ``T_k|k`` with the anchor as it was estimated at the anchor frame, ``A|a``.
When later measurements correct the attitude (a tilt the accelerometer shows only once the
car moves), the correction moves ``T_k`` but not ``A|a``, and the whole track turns with it.
The fixed-point smoother (Gelb, "Applied Optimal Estimation", 1974, sec. 5.4; Simon,
"Optimal State Estimation", 2006, sec. 9.2) keeps the anchor's error ``x_a = [dp,
dtheta]`` as a state no process moves: its covariance ``P_aa`` and its cross-covariance
``C = Cov(x_a, x_k)`` with the filter's error state.

- Propagation ``x_k+1 = F x_k + w`` (and the pose cloning, a linear map): ``C <- C F^T``.
- An update with innovation ``r``, covariance ``S`` and gain ``K = P H^T S^-1`` corrects
  the anchor by ``K_a r`` with ``K_a = C H^T S^-1``, and gives ``P_aa <- P_aa - K_a S
  K_a^T`` and ``C <- C (I - K H)^T`` (for any gain ``K``).

Every correction uses measurements up to frame k only, so the anchor ``A|k`` and the
relative pose ``A|k^-1 T_k|k`` are causal. Attitude errors are in the level frame, as the
filter's (``R_true = exp(dtheta) R``). Pure numpy.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from odofuse.core.geometry import make_T, so3_exp

__all__ = ["FixedPointPose"]


@dataclass(frozen=True)
class FixedPointPose:
    """The fixed-point smoothed pose of the anchor frame (module docstring). Each step
    returns a new one (the filter replaces it, as it replaces its arrays).

    Attributes
    ----------
    p_level_m : (3,) the anchor's position (level frame, m) given every measurement so far.
    R_level_imu : (3, 3) its attitude.
    P_aa : (6, 6) covariance of its ``[dp, dtheta]``.
    C : (6, n) ``Cov(x_a, x_k)`` with the filter's current error state.
    idx : (6,) the indexes of ``[dp, dtheta]`` in the filter's error state.
    frozen : the anchor's estimate is no longer corrected (:meth:`freeze`); ``C`` still
        follows the filter, as the cross-covariance of that fixed estimate's error.
    """

    p_level_m: np.ndarray
    R_level_imu: np.ndarray
    P_aa: np.ndarray
    C: np.ndarray
    idx: np.ndarray
    frozen: bool = False

    @classmethod
    def start(cls, p_level_m: np.ndarray, R_level_imu: np.ndarray, P: np.ndarray,
              idx: np.ndarray) -> FixedPointPose:
        """Anchor on the filter's current pose ``(p_level_m, R_level_imu)``, whose error
        covariance (n, n) is ``P``; ``idx``: the 6 indexes of ``[dp, dtheta]`` in it."""
        idx = np.asarray(idx, int)
        if idx.shape != (6,):
            raise ValueError(f"FixedPointPose.start: idx must hold 6 indexes, got shape "
                             f"{idx.shape}")
        P = np.asarray(P, float)
        return cls(np.asarray(p_level_m, float).copy(), np.asarray(R_level_imu, float).copy(),
                   P[np.ix_(idx, idx)].copy(), P[idx, :].copy(), idx)

    def propagated(self, F: np.ndarray) -> FixedPointPose:
        """After a linear map of the filter's error state, ``x <- F x (+ w)``."""
        return dataclasses.replace(self, C=self.C @ np.asarray(F, float).T)

    def updated(self, r: np.ndarray, H: np.ndarray, S: np.ndarray, K: np.ndarray
                ) -> FixedPointPose:
        """After the filter's update: innovation ``r`` (m,), its Jacobian ``H`` (m, n) and
        covariance ``S`` (m, m), and the gain ``K`` (n, m) the filter applied."""
        CHt = self.C @ H.T
        if self.frozen:
            return dataclasses.replace(self, C=self.C - CHt @ K.T)
        K_a = np.linalg.solve(S, CHt.T).T
        dx = K_a @ r
        P_aa = self.P_aa - K_a @ S @ K_a.T
        return dataclasses.replace(self, p_level_m=self.p_level_m + dx[:3],
                                   R_level_imu=so3_exp(dx[3:]) @ self.R_level_imu,
                                   P_aa=0.5 * (P_aa + P_aa.T), C=self.C - CHt @ K.T)

    def freeze(self) -> FixedPointPose:
        """Stop correcting the anchor: later updates leave its estimate and covariance."""
        return dataclasses.replace(self, frozen=True)

    @property
    def T_level_imu(self) -> np.ndarray:
        """(4, 4) the anchor's pose given every measurement so far."""
        return make_T(self.R_level_imu, self.p_level_m)

    def cross_pos_att(self) -> np.ndarray:
        """(6, 6) ``Cov(x_k, x_a)`` of the filter's current ``[dp, dtheta]`` with the
        anchor's."""
        return self.C[:, self.idx].T.copy()
