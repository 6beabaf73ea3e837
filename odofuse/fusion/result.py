"""What every estimator returns: :class:`FusionResult` (a level-frame track, its spread and
covariances, and free-form extras)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from odofuse.core.types import Trajectory
from odofuse.errors import FusionError

__all__ = ["FusionResult"]


@dataclass(frozen=True)
class FusionResult:
    """An estimator's output.

    Attributes
    ----------
    trajectory : ``Trajectory(t_s, T_level_imu, world="level", body="imu")``.
    spread_m : (N,) particle-cloud position spread, or sqrt of the position covariance trace (m).
    n_gps_rejected : GPS fixes rejected by innovation gating.
    info : free-form extras (intermediate stage tracks, timings, settings). A smoothed
        result keeps its causal track's covariances in ``info["pos_cov_filtered_m2"]`` and
        ``info["pos_att_cov_filtered"]`` (:meth:`covariances`).
    pos_cov_m2 : (N, 3, 3) covariance of the IMU position (level frame, m^2), or None where
        the estimator states none.
    pos_att_cov : (N, 6, 6) covariance of ``[position (m), attitude error (rad)]`` (level
        frame; ``R_true = exp(dtheta) R``), or None; where given, its position block is
        ``pos_cov_m2``. It carries a position to another body point (a lever arm).
    """

    trajectory: Trajectory
    spread_m: np.ndarray
    n_gps_rejected: int = 0
    info: dict[str, Any] = field(default_factory=dict)
    pos_cov_m2: np.ndarray | None = None
    pos_att_cov: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = len(self.trajectory)
        s = np.array(self.spread_m, dtype=float)
        if s.shape != (n,):
            raise FusionError(f"FusionResult.spread_m: expected ({n},), got {s.shape}")
        s.setflags(write=False)
        object.__setattr__(self, "spread_m", s)
        for name, d in (("pos_cov_m2", 3), ("pos_att_cov", 6)):
            value = getattr(self, name)
            if value is None:
                continue
            c = np.array(value, dtype=float)
            if c.shape != (n, d, d):
                raise FusionError(f"FusionResult.{name}: expected ({n}, {d}, {d}), got "
                                  f"{c.shape}")
            c.setflags(write=False)
            object.__setattr__(self, name, c)
        if self.pos_att_cov is not None and self.pos_cov_m2 is None:
            object.__setattr__(self, "pos_cov_m2", self.pos_att_cov[:, :3, :3])

    def covariances(self, causal: bool = False) -> tuple[np.ndarray | None, np.ndarray | None]:
        """``(pos_cov_m2, pos_att_cov)`` of the output track, or of its causal track.

        The causal track of a filter's output (``info["smoothed"]`` False) is the output
        itself; a smoothed result keeps its causal covariances in ``info`` (None where it
        has none: a batch solution).
        """
        if not causal or self.info.get("smoothed") is False:
            return self.pos_cov_m2, self.pos_att_cov
        return self.info.get("pos_cov_filtered_m2"), self.info.get("pos_att_cov_filtered")

    def anchor_cross_covariance(self, anchor: int, causal: bool = False) -> np.ndarray | None:
        """(N, 6, 6) ``Cov([dp, dtheta]_k, [dp, dtheta]_anchor)`` of the output (or causal)
        track's errors, which make the covariance of the track anchored on its pose at frame
        ``anchor``, or None where the estimator gives none for that frame
        (``info["pos_att_cross_anchors"]``, ``info["pos_att_cross"]`` /
        ``["pos_att_cross_filtered"]``)."""
        smoothed = bool(self.info.get("smoothed")) and not causal
        anchors = self.info.get("pos_att_cross_anchors" if smoothed else
                                "pos_att_cross_filtered_anchors",
                                self.info.get("pos_att_cross_anchors"))
        if anchors is None or anchor not in list(anchors):
            return None
        cross = self.info.get("pos_att_cross" if smoothed else "pos_att_cross_filtered")
        return None if cross is None else cross[list(anchors).index(anchor)]

    def anchor_covariance(self, anchor: int, causal: bool = False) -> np.ndarray | None:
        """(N, 6, 6) covariance of the anchor's ``[dp, dtheta]`` as the track at each frame
        has it, where it changes along the track: the causal track of the joint filter
        without GPS is relative to its anchor's fixed-point estimate
        (``info["pos_att_anchor_cov_filtered"]``, :mod:`odofuse.fusion.fixed_point`).
        None: the anchor's own covariance at its frame."""
        smoothed = bool(self.info.get("smoothed")) and not causal
        if smoothed or self.info.get("fixed_point_anchor") != anchor:
            return None
        return self.info.get("pos_att_anchor_cov_filtered")
