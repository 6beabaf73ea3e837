"""Filter consistency: the normalised estimation error squared (NEES) of positions.

A filter that states a position covariance ``C_k`` per frame is consistent when its error
``e_k`` (estimate minus truth) is distributed as ``N(0, C_k)``: then ``NEES_k = e_k^T C_k^-1
e_k`` is chi-square with 3 degrees of freedom (mean 3), and the error lies inside the
3-sigma ellipsoid (Mahalanobis distance <= 3, ``NEES_k <= 9``) in 97.07 % of the frames.
A mean NEES well above 3 (coverage below that) is an overconfident filter, one well below 3
(coverage near 1) a uselessly wide one (Bar-Shalom, Li and Kirubarajan 2001, sec. 5.4;
OpenVINS's ``ov_eval`` reports the same figure).

The covariance has to describe the error that is scored: the same body point (the IMU or,
through a lever arm, the camera), in the same frame (``C' = R C R^T`` under a change of
frame), and, for a track anchored on a pose of its own, the error relative to that pose.
Pure numpy; no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from odofuse.core.consistency_support import effective_frames, whitened_errors
from odofuse.core.geometry import inv_T, skew
from odofuse.core.metrics import associate_by_time
from odofuse.core.types import Trajectory
from odofuse.errors import OdofuseError

__all__ = ["MAHALANOBIS2_3SIGMA", "CHI2_3DOF_3SIGMA_COVERAGE", "PositionConsistency",
           "PositionCovariance", "nees", "position_consistency", "rotate_covariance",
           "lever_arm_covariance", "anchored_covariance", "output_covariance",
           "consistency_figures"]

MAHALANOBIS2_3SIGMA = 9.0
"""Squared Mahalanobis distance of the 3-sigma ellipsoid (``NEES <= 9``)."""
CHI2_3DOF_3SIGMA_COVERAGE = 0.9707091134651118
"""``P(chi2_3 <= 9)``: the coverage of the 3-sigma ellipsoid for a consistent 3-D filter."""


@dataclass(frozen=True)
class PositionConsistency:
    """NEES summary over the frames that have a truth.

    Attributes
    ----------
    nees_mean : mean NEES (3 for a consistent filter); inf when some frame's error lies
        along a direction the covariance states as exact.
    coverage_3sigma : fraction of frames with ``NEES <= 9``.
    n_frames : frames counted (finite error and covariance).
    """

    nees_mean: float
    coverage_3sigma: float
    n_frames: int


def _sym(C: np.ndarray) -> np.ndarray:
    return 0.5 * (C + np.swapaxes(C, -1, -2))


def nees(err: np.ndarray, cov: np.ndarray, rtol: float = 1e-12) -> np.ndarray:
    """(N,) NEES ``e_k^T C_k^-1 e_k`` of (N, D) errors under (N, D, D) covariances.

    A singular ``C_k`` is handled by its eigen-decomposition: a direction whose variance is
    at most ``rtol`` times the largest (or not positive) is one the filter states as exact,
    so an error along it gives ``inf`` and no error along it adds nothing. ``C_k == 0``
    with ``e_k == 0`` gives 0. A frame whose error or covariance is not finite gives NaN.

    Parameters
    ----------
    err : (N, D) errors. cov : (N, D, D) symmetric covariances, in the errors' units
        squared. rtol : relative eigenvalue tolerance of a singular direction.
    """
    e = np.asarray(err, dtype=float)
    C = np.asarray(cov, dtype=float)
    if e.ndim != 2 or C.shape != e.shape + (e.shape[1],):
        raise ValueError(f"nees: errors (N, D) and covariances (N, D, D), got {e.shape} "
                         f"and {C.shape}")
    out = np.full(len(e), np.nan)
    ok = np.all(np.isfinite(e), axis=1) & np.all(np.isfinite(C.reshape(len(C), -1)), axis=1)
    if not ok.any():
        return out
    lam, V = np.linalg.eigh(_sym(C[ok]))
    proj = np.einsum("nji,nj->ni", V, e[ok])  # error along each eigenvector
    scale = np.max(np.abs(lam), axis=1, keepdims=True)
    exact = lam <= rtol * scale
    tiny = np.abs(proj) <= 1e-12 * (1.0 + np.linalg.norm(e[ok], axis=1, keepdims=True))
    with np.errstate(divide="ignore", invalid="ignore"):
        terms = np.where(exact, np.where(tiny, 0.0, np.inf), proj**2 / np.where(exact, 1.0,
                                                                                  lam))
    out[ok] = np.sum(terms, axis=1)
    return out


def position_consistency(err: np.ndarray, cov: np.ndarray) -> PositionConsistency:
    """Mean NEES and 3-sigma coverage of (N, 3) errors under (N, 3, 3) covariances.

    Frames with a non-finite error (no truth) or covariance are left out; with none left
    both figures are NaN.
    """
    d2 = nees(err, cov)
    d2 = d2[~np.isnan(d2)]
    if len(d2) == 0:
        return PositionConsistency(float("nan"), float("nan"), 0)
    return PositionConsistency(float(np.mean(d2)), float(np.mean(d2 <= MAHALANOBIS2_3SIGMA)),
                               int(len(d2)))


def rotate_covariance(R: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """``R C R^T``: covariances (..., 3, 3) of vectors expressed in a frame turned by ``R``
    ((3, 3) or (..., 3, 3), the rotation that maps the vectors: ``v' = R v``)."""
    R = np.asarray(R, dtype=float)
    return _sym(R @ np.asarray(cov, dtype=float) @ np.swapaxes(R, -1, -2))


def _lever_jacobian(R_world_body: np.ndarray, t_body_point_m: np.ndarray) -> np.ndarray:
    """(N, 3, 6) first-order map of ``[dp, dtheta]`` to the error of the point
    ``p + R t``: ``[I, -[R t]x]`` (attitude errors in the world frame, ``R_true =
    exp(dtheta) R``)."""
    Rt = np.asarray(R_world_body, float) @ np.asarray(t_body_point_m, float)
    J = np.zeros(Rt.shape[:-1] + (3, 6))
    J[..., :, :3] = np.eye(3)
    J[..., :, 3:] = -skew(Rt)
    return J


def lever_arm_covariance(cov_pos_att: np.ndarray, R_world_body: np.ndarray,
                         t_body_point_m: np.ndarray) -> np.ndarray:
    """(N, 3, 3) covariance of the point ``t_body_point_m`` of the body, first order.

    The point's position is ``p + R t``; with the world-frame attitude error ``R_true =
    exp(dtheta) R`` its error is ``dp - [R t]x dtheta``, so ``C = J P J^T`` with ``J = [I,
    -[R t]x]``: the lever arm adds the attitude uncertainty.

    Parameters
    ----------
    cov_pos_att : (N, 6, 6) covariance of ``[position (m), attitude error (rad)]``, world
        frame. R_world_body : (N, 3, 3) attitudes. t_body_point_m : (3,) the point in the
        body frame (m).
    """
    J = _lever_jacobian(R_world_body, t_body_point_m)
    return _sym(J @ np.asarray(cov_pos_att, float) @ np.swapaxes(J, -1, -2))


def anchored_covariance(cov_pos_att: np.ndarray, cross_pos_att: np.ndarray,
                        R_world_body: np.ndarray, p_world_m: np.ndarray,
                        t_body_point_m: np.ndarray, anchor: int = 0,
                        anchor_cov_pos_att: np.ndarray | None = None) -> np.ndarray:
    """(N, 3, 3) covariance of a track's point relative to its pose at frame ``anchor``.

    A relative track is scored after it is moved rigidly onto the truth at one of its poses
    (its first): ``q'_k = R_a^T (q_k - q_a)``. To first order its error is ``R_a^T (M_k x_a
    - J_k x_k)`` with ``x = [dp, dtheta]`` the body's errors (``p_true = p + dp``, ``R_true =
    exp(dtheta) R``), ``J_k = [I, -[R_k t]x]`` (the point's error) and ``M_k = [I, -[q_k -
    p_a]x]`` (the anchor's error moves the whole track: its position, and its attitude
    error turns the track about the anchor). So the covariance, in world axes (turn it with
    :func:`rotate_covariance`), is ``J P_k J^T + M P_a M^T - J X_k M^T - M X_k^T J^T`` with
    ``X_k = Cov(x_k, x_a)``: zero at the anchor, and without the errors the anchoring
    removes (the initial position and heading of a track without an absolute sensor).
    Rounding below zero is clipped.

    Parameters
    ----------
    cov_pos_att : (N, 6, 6) covariance of ``[position (m), attitude error (rad)]`` of the
        body, world frame. cross_pos_att : (N, 6, 6) ``Cov(x_k, x_anchor)``
        (:mod:`odofuse.fusion.cross_covariance`). R_world_body : (N, 3, 3) attitudes.
        p_world_m : (N, 3) body positions. t_body_point_m : (3,) the scored point in the body
        frame. anchor : the frame the track is anchored at (frames with a non-finite
        ``cross_pos_att``, those before it, give NaN).
    anchor_cov_pos_att : (N, 6, 6) the anchor's covariance as frame k's estimate has it, in
        place of ``cov_pos_att[anchor]``, where the anchor is re-estimated along the track
        (a fixed-point smoother's, :mod:`odofuse.fusion.fixed_point`; ``X_k`` is then the
        cross-covariance with that estimate); None: ``cov_pos_att[anchor]``.
    """
    P = np.asarray(cov_pos_att, float)
    X = np.asarray(cross_pos_att, float)
    R = np.asarray(R_world_body, float)
    p = np.asarray(p_world_m, float)
    J = _lever_jacobian(R, t_body_point_m)
    q = p + np.einsum("nij,j->ni", R, np.asarray(t_body_point_m, float))
    M = np.zeros_like(J)
    M[..., :, :3] = np.eye(3)
    M[..., :, 3:] = -skew(q - p[anchor])
    JXM = J @ X @ np.swapaxes(M, -1, -2)
    P_a = P[anchor] if anchor_cov_pos_att is None else np.asarray(anchor_cov_pos_att, float)
    C = (J @ P @ np.swapaxes(J, -1, -2) + M @ P_a @ np.swapaxes(M, -1, -2)
         - JXM - np.swapaxes(JXM, -1, -2))
    C = _sym(C)
    ok = np.all(np.isfinite(C.reshape(len(C), -1)), axis=1)  # NaN before the anchor
    lam, V = np.linalg.eigh(C[ok])
    C[ok] = _sym((V * np.maximum(lam, 0.0)[..., None, :]) @ np.swapaxes(V, -1, -2))
    return C


@dataclass(frozen=True)
class PositionCovariance:
    """A track's position covariance per frame, in the frame its trajectory file is written in.

    Attributes
    ----------
    t_s : (N,) frame times (s). cov_m2 : (N, 3, 3) covariance of the position of ``body``
        in ``world`` (m^2). world, body : the frames (those of the track it belongs to).
    anchor_t_s : for a track anchored on a pose of its own, the time of that pose: the
        covariance is of the position relative to it (:func:`anchored_covariance`); None
        for an absolute track.
    """

    t_s: np.ndarray
    cov_m2: np.ndarray
    world: str
    body: str
    anchor_t_s: float | None = None

    def __post_init__(self) -> None:
        t = np.array(self.t_s, dtype=float)
        C = np.array(self.cov_m2, dtype=float)
        if t.ndim != 1 or C.shape != (len(t), 3, 3):
            raise OdofuseError(f"PositionCovariance: times (N,) and covariances (N, 3, 3), got "
                               f"{t.shape} and {C.shape}")
        t.setflags(write=False)
        C.setflags(write=False)
        object.__setattr__(self, "t_s", t)
        object.__setattr__(self, "cov_m2", C)


def output_covariance(level: Trajectory, out: Trajectory, T_body_point: np.ndarray,
                      cov_pos_att: np.ndarray | None, cov_pos_m2: np.ndarray | None,
                      anchor: int | None = None, cross_pos_att: np.ndarray | None = None,
                      anchor_cov_pos_att: np.ndarray | None = None,
                      ) -> PositionCovariance | None:
    """The covariance of an output-frame track ``out`` from its level-frame estimate.

    ``out`` is ``level`` after a fixed change of frame ``W`` and of body point:
    ``T_out_k = W @ T_level_k @ T_body_point``. The covariance of the point
    (:func:`lever_arm_covariance`, or :func:`anchored_covariance` for a track anchored at
    frame ``anchor``) is turned into ``out``'s world, ``C' = R_W C R_W^T``. With only a
    position covariance (no attitude block) the lever arm's attitude term is left out.

    Parameters
    ----------
    level : the estimate in the level frame (body = the covariance's body). out : the same
        poses in the output frame. T_body_point : (4, 4) pose of ``out``'s body in
        ``level``'s body. cov_pos_att : (N, 6, 6) ``[position, attitude]`` covariance
        (level frame), or None. cov_pos_m2 : (N, 3, 3) position covariance, used when
        ``cov_pos_att`` is None. anchor : the frame ``out`` is anchored at, or None.
        cross_pos_att : (N, 6, 6) ``Cov(x_k, x_anchor)``, needed with ``anchor``.
        anchor_cov_pos_att : (N, 6, 6) the anchor's covariance as frame k's estimate has it
        (:func:`anchored_covariance`), or None.

    Returns
    -------
    The covariance, or None for an anchored track without ``cov_pos_att`` and
    ``cross_pos_att`` (the covariance of its error is then unknown).
    """
    if len(level) != len(out):
        raise OdofuseError(f"output_covariance: {len(level)} level poses, {len(out)} output")
    X = np.asarray(T_body_point, float)
    W = out.T_world_body[0] @ inv_T(X) @ inv_T(level.T_world_body[0])
    t = X[:3, 3]
    R, p = level.R_world_body, level.p_world_m
    if anchor is not None:
        if cov_pos_att is None or cross_pos_att is None:
            return None
        C = anchored_covariance(cov_pos_att, cross_pos_att, R, p, t, anchor,
                                anchor_cov_pos_att)
    elif cov_pos_att is not None:
        C = lever_arm_covariance(cov_pos_att, R, t)
    elif cov_pos_m2 is not None:
        C = _sym(np.asarray(cov_pos_m2, float))
    else:
        raise OdofuseError("output_covariance: no covariance given")
    return PositionCovariance(out.t_s, rotate_covariance(W[:3, :3], C), out.world, out.body,
                              None if anchor is None else float(out.t_s[anchor]))


def consistency_figures(track: Trajectory, cov: PositionCovariance, gt: Trajectory,
                        max_diff_s: float) -> dict[str, float]:
    """``nees_pos_mean``, ``pos_3sigma_coverage`` and ``nees_pos_n_eff`` of ``track``
    against ``gt``: the last is how many independent frames the NEES is worth
    (:func:`odofuse.core.consistency_support.effective_frames`).

    The poses are paired by time as the other figures are
    (:func:`odofuse.core.metrics.associate_by_time`); frames without a truth are left out,
    and so is the anchor of an anchored track (its error is zero by construction, up to the
    rounding of the truth, and so is its covariance).

    Parameters
    ----------
    track : the scored track (the world of ``gt``). cov : its covariance, one per pose of
        ``track``, in the same world and body. gt : the truth. max_diff_s : pairing tolerance.
    """
    if len(cov.t_s) != len(track) or not np.array_equal(cov.t_s, track.t_s):
        raise OdofuseError("consistency_figures: the covariance is not on the track's times")
    est, ref = associate_by_time(track, gt, max_diff_s=max_diff_s)
    idx = np.searchsorted(track.t_s, est.t_s)
    keep = np.ones(len(idx), bool) if cov.anchor_t_s is None else est.t_s != cov.anchor_t_s
    err, C = (est.p_world_m - ref.p_world_m)[keep], cov.cov_m2[idx[keep]]
    pc = position_consistency(err, C)
    return {"nees_pos_mean": pc.nees_mean, "pos_3sigma_coverage": pc.coverage_3sigma,
            "nees_pos_n_eff": effective_frames(whitened_errors(err, C))}
