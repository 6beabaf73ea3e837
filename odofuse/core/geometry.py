"""Rigid-body geometry on stacked arrays (pure numpy/scipy, no I/O).

Conventions: ``T_a_b`` is the pose of frame ``b`` in frame ``a`` so that
``p_a = T_a_b @ p_b``; stacks are ``(N, 4, 4)``. Angles are radians.
Euler angles follow KITTI's OXTS: ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

__all__ = [
    "make_T",
    "inv_T",
    "relative_T",
    "chain_relative",
    "transform_points",
    "rot_from_rpy",
    "nearest_rotation",
    "rpy_from_rot",
    "skew",
    "so3_exp",
    "so3_log",
    "wrap_angle",
    "circular_mean",
    "angle_between_rotations",
    "rot_z",
    "interpolate_poses",
]


def make_T(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Homogeneous transforms from rotations and translations.

    Parameters
    ----------
    R : (..., 3, 3) rotation matrices.
    t : (..., 3) translations (metres).

    Returns
    -------
    (..., 4, 4) transforms.
    """
    R = np.asarray(R, dtype=float)
    t = np.asarray(t, dtype=float)
    T = np.zeros(R.shape[:-2] + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = t
    T[..., 3, 3] = 1.0
    return T


def inv_T(T: np.ndarray) -> np.ndarray:
    """Inverse of (..., 4, 4) rigid transforms, using R^T (exact for rotations)."""
    T = np.asarray(T, dtype=float)
    R_t = np.swapaxes(T[..., :3, :3], -1, -2)
    t = -np.einsum("...ij,...j->...i", R_t, T[..., :3, 3])
    return make_T(R_t, t)


def relative_T(T_world_body: np.ndarray, delta: int = 1) -> np.ndarray:
    """Relative motions ``T_prev_curr = inv(T_world_prev) @ T_world_curr``.

    Parameters
    ----------
    T_world_body : (N, 4, 4) poses.
    delta : frame gap between ``prev`` and ``curr``.

    Returns
    -------
    (N - delta, 4, 4) relative poses.
    """
    T = np.asarray(T_world_body, dtype=float)
    return inv_T(T[:-delta]) @ T[delta:]


def chain_relative(T_prev_curr: np.ndarray, T_world_first: np.ndarray | None = None) -> np.ndarray:
    """Chain (N-1, 4, 4) relative motions into (N, 4, 4) poses starting at ``T_world_first``."""
    T_rel = np.asarray(T_prev_curr, dtype=float)
    out = np.empty((len(T_rel) + 1, 4, 4))
    out[0] = np.eye(4) if T_world_first is None else T_world_first
    for i, T in enumerate(T_rel):
        out[i + 1] = out[i] @ T
    return out


def transform_points(T_a_b: np.ndarray, p_b: np.ndarray) -> np.ndarray:
    """Apply a (4, 4) transform to (N, 3) points: returns ``p_a`` (N, 3)."""
    p_b = np.asarray(p_b, dtype=float)
    return p_b @ T_a_b[:3, :3].T + T_a_b[:3, 3]


def rot_from_rpy(roll_rad: ArrayLike, pitch_rad: ArrayLike, yaw_rad: ArrayLike) -> np.ndarray:
    """Rotation matrices ``Rz(yaw) Ry(pitch) Rx(roll)``; inputs (N,) or scalars -> (N, 3, 3)."""
    from scipy.spatial.transform import Rotation

    rpy = np.stack(np.broadcast_arrays(roll_rad, pitch_rad, yaw_rad), axis=-1).reshape(-1, 3)
    return Rotation.from_euler("ZYX", rpy[:, ::-1]).as_matrix()


def rpy_from_rot(R: np.ndarray) -> np.ndarray:
    """Inverse of :func:`rot_from_rpy`: (N, 3, 3) -> (N, 3) roll, pitch, yaw (rad)."""
    from scipy.spatial.transform import Rotation

    R = np.asarray(R, dtype=float).reshape(-1, 3, 3)
    return Rotation.from_matrix(R).as_euler("ZYX")[:, ::-1]


def nearest_rotation(R: np.ndarray) -> np.ndarray:
    """The rotation nearest (Frobenius norm) to each (..., 3, 3) matrix: ``U diag(1, 1, d) V^T``
    of its SVD, ``d`` making the determinant +1. A product of rounded calibration matrices is
    a rotation only to ~1e-7; a quaternion (a ROS ``/tf_static``) keeps this projection."""
    R = np.asarray(R, dtype=float)
    U, _, Vt = np.linalg.svd(R)
    d = np.sign(np.linalg.det(U @ Vt))
    D = np.zeros(R.shape[:-2] + (3, 3))
    D[..., 0, 0] = D[..., 1, 1] = 1.0
    D[..., 2, 2] = d
    return U @ D @ Vt


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrices ``[v]_x`` of vectors (..., 3) -> (..., 3, 3)."""
    v = np.asarray(v, dtype=float)
    if v.ndim == 1:  # the filter's hot path: one vector
        return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


def so3_exp(rotvec_rad: np.ndarray) -> np.ndarray:
    """Rotation matrices from rotation vectors (..., 3) -> (..., 3, 3)."""
    from scipy.spatial.transform import Rotation

    rv = np.asarray(rotvec_rad, dtype=float)
    return Rotation.from_rotvec(rv.reshape(-1, 3)).as_matrix().reshape(rv.shape[:-1] + (3, 3))


def so3_log(R: np.ndarray) -> np.ndarray:
    """Rotation vectors (..., 3) of rotation matrices (..., 3, 3)."""
    from scipy.spatial.transform import Rotation

    R = np.asarray(R, dtype=float)
    return Rotation.from_matrix(R.reshape(-1, 3, 3)).as_rotvec().reshape(R.shape[:-2] + (3,))


def angle_between_rotations(R_a: np.ndarray, R_b: np.ndarray) -> np.ndarray:
    """Geodesic angle (rad) between stacked rotations (..., 3, 3) -> (...)."""
    R_ab = np.swapaxes(R_a, -1, -2) @ R_b
    cos = (np.trace(R_ab, axis1=-2, axis2=-1) - 1.0) / 2.0
    return np.arccos(np.clip(cos, -1.0, 1.0))


def wrap_angle(angle_rad: np.ndarray) -> np.ndarray:
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(angle_rad) + np.pi) % (2.0 * np.pi) - np.pi


def circular_mean(
    angle_rad: np.ndarray, weights: np.ndarray | None = None, axis: int = 0
) -> np.ndarray:
    """Weighted circular mean of angles along ``axis`` (never a plain mean of wrapped angles)."""
    a = np.asarray(angle_rad, dtype=float)
    w = np.ones_like(a) if weights is None else np.broadcast_to(np.asarray(weights), a.shape)
    return np.arctan2((w * np.sin(a)).sum(axis=axis), (w * np.cos(a)).sum(axis=axis))


def rot_z(yaw_rad: ArrayLike) -> np.ndarray:
    """Rotations about z by ``yaw_rad`` (N,) -> (N, 3, 3)."""
    y = np.atleast_1d(np.asarray(yaw_rad, dtype=float))
    c, s = np.cos(y), np.sin(y)
    R = np.zeros(y.shape + (3, 3))
    R[..., 0, 0], R[..., 0, 1], R[..., 1, 0], R[..., 1, 1], R[..., 2, 2] = c, -s, s, c, 1.0
    return R


def interpolate_poses(t_s: np.ndarray, T_world_body: np.ndarray,
                      t_query_s: np.ndarray) -> np.ndarray:
    """Poses at other times: piecewise constant-velocity interpolation between samples.

    Between the samples ``k`` and ``k+1`` that bracket a query time the position is linear
    in time and the rotation follows the geodesic (``R_k exp(f log(R_k^T R_k+1))``, ``f``
    the fraction of the interval); a query before the first or after the last sample
    extrapolates the first or last interval's motion.

    Parameters
    ----------
    t_s : (N,) strictly increasing sample times (s), N >= 2.
    T_world_body : (N, 4, 4) poses at ``t_s``.
    t_query_s : (M,) query times (s).

    Returns
    -------
    (M, 4, 4) poses of the body in the same world frame at ``t_query_s``.
    """
    t = np.asarray(t_s, dtype=float).reshape(-1)
    T = np.asarray(T_world_body, dtype=float)
    tq = np.asarray(t_query_s, dtype=float).reshape(-1)
    if len(t) < 2 or T.shape != (len(t), 4, 4) or not np.all(np.diff(t) > 0):
        raise ValueError(f"interpolate_poses: need N >= 2 increasing times and (N, 4, 4) "
                         f"poses, got {t.shape} and {T.shape}")
    k = np.clip(np.searchsorted(t, tq, side="right") - 1, 0, len(t) - 2)
    f = (tq - t[k]) / (t[k + 1] - t[k])
    R_a, R_b = T[k, :3, :3], T[k + 1, :3, :3]
    dR = so3_log(np.einsum("nji,njk->nik", R_a, R_b))
    R = R_a @ so3_exp(f[:, None] * dR)
    p = T[k, :3, 3] + f[:, None] * (T[k + 1, :3, 3] - T[k, :3, 3])
    return make_T(R, p)
