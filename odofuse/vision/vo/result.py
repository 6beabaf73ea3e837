"""What the VO returns: the relative poses of all pairs and their per-pair statistics."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from odofuse.core.geometry import chain_relative
from odofuse.errors import VisionError

__all__ = ["VoResult"]


@dataclass(frozen=True)
class VoResult:
    """Frame-to-frame VO over N frames.

    Attributes
    ----------
    T_prev_curr : (N-1, 4, 4) pose of cam0 at ``t+1`` in cam0 at ``t``.
    n_matches : (N-1,) descriptor matches with a valid 3-D point at ``t``.
    n_inliers : (N-1,) RANSAC inliers (0 for a failed pair).
    reproj_rms_px : (N-1,) RMS reprojection error of the inliers at ``t+1`` after refinement
        (px), NaN for a failed pair.
    failed : (N-1,) True where the pair failed and the previous motion was carried.
    cov_prev_curr : (N-1, 6, 6) covariance of each pair's ``[dt (m), phi (rad)]`` in cam0
        axes, ``T_vo = [R exp(phi), t + dt]`` of ``T_prev_curr = [R, t]`` (translation in
        the previous cam0, rotation error right-multiplied), from the reprojection
        Jacobian of the inliers at the refined pose (:mod:`odofuse.core.pnp_covariance`);
        NaN for a failed pair; None where not computed.
    """

    T_prev_curr: np.ndarray
    n_matches: np.ndarray
    n_inliers: np.ndarray
    reproj_rms_px: np.ndarray
    failed: np.ndarray
    cov_prev_curr: np.ndarray | None = None

    def __post_init__(self) -> None:
        T = np.array(self.T_prev_curr, dtype=float).reshape(-1, 4, 4)
        n = len(T)
        arrays = {"n_matches": (self.n_matches, int), "n_inliers": (self.n_inliers, int),
                  "reproj_rms_px": (self.reproj_rms_px, float), "failed": (self.failed, bool)}
        if not np.all(np.isfinite(T)):
            raise VisionError("VoResult: non-finite relative poses")
        T.setflags(write=False)
        object.__setattr__(self, "T_prev_curr", T)
        for name, (value, dtype) in arrays.items():
            arr: np.ndarray = np.array(value, dtype=dtype).reshape(-1)
            if len(arr) != n:
                raise VisionError(f"VoResult.{name}: {len(arr)} values for {n} pairs")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if self.cov_prev_curr is not None:
            cov = np.array(self.cov_prev_curr, dtype=float)
            if cov.shape != (n, 6, 6):
                raise VisionError(f"VoResult.cov_prev_curr: expected ({n}, 6, 6), got "
                                  f"{cov.shape}")
            cov.setflags(write=False)
            object.__setattr__(self, "cov_prev_curr", cov)

    def __len__(self) -> int:
        return len(self.T_prev_curr)

    @property
    def n_failed(self) -> int:
        """Number of failed pairs."""
        return int(self.failed.sum())

    def T_first_cam0(self) -> np.ndarray:
        """(N, 4, 4) chained trajectory: pose of cam0 at each frame in cam0 at frame 0."""
        return chain_relative(self.T_prev_curr)

