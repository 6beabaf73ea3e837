"""Trajectory error metrics as evo computes them (pure numpy/scipy, no I/O).

The estimate ``est`` and the reference ``ref`` are :class:`~odofuse.core.types.Trajectory`
objects in the same frames, associated by index (pose ``i`` of one belongs to pose ``i`` of
the other); :func:`associate_by_time` builds such a pair from timestamps, like evo's
``sync.associate_trajectories``.

Definitions follow evo 1.38 (ATE = evo's APE on the translation part, RPE with
``E = inv(inv(ref_i) ref_j) @ (inv(est_i) est_j)``). Every key returned carries its unit.
The KITTI devkit's segment errors are in :mod:`odofuse.core.kitti_devkit`, the thesis's
figures in :mod:`odofuse.core.thesis_metrics`, every headline figure of a pair in
:mod:`odofuse.core.standard_metrics`.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from odofuse.core._align import Similarity, umeyama
from odofuse.core.geometry import inv_T, so3_log
from odofuse.core.timing import associate
from odofuse.core.types import Trajectory
from odofuse.errors import OdofuseError

__all__ = [
    "AlignMode",
    "Similarity",
    "align_trajectory",
    "anchor_at_first",
    "associate_by_time",
    "ate",
    "check_pair",
    "drift_pct",
    "error_stats",
    "heading_error_rad",
    "infer_vertical_axis",
    "planar_axes",
    "position_error_m",
    "rotation_error_rad",
    "rpe",
]

AlignMode = Literal["none", "origin", "se3", "sim3"]


# --------------------------------------------------------------------------- helpers
def check_pair(est: Trajectory, ref: Trajectory) -> None:
    """Raise unless ``est`` and ``ref`` are associated (equal lengths) and not empty."""
    if len(est) != len(ref):
        raise OdofuseError(
            f"metrics: estimate has {len(est)} poses but reference {len(ref)};"
            " associate them first (associate_by_time)"
        )
    if len(est) == 0:
        raise OdofuseError("metrics: empty trajectories")


def _angle_rad(R: np.ndarray) -> np.ndarray:
    """Geodesic angle (rad) of (N, 3, 3) rotations: norm of the log map (as evo)."""
    return np.linalg.norm(so3_log(R), axis=-1)


def error_stats(err: np.ndarray, prefix: str, unit: str) -> dict[str, float]:
    """Statistics of an error array, keys ``<prefix>_<stat>_<unit>``.

    Parameters
    ----------
    err : (N,) non-negative errors (or signed, for std).
    prefix : e.g. ``"ate_se3"``. unit : e.g. ``"m"``, ``"deg"``.

    Returns
    -------
    ``rmse``, ``mean``, ``median``, ``std``, ``min``, ``max`` (NaN when ``err`` is empty).
    """
    e = np.asarray(err, dtype=float)
    names = ("rmse", "mean", "median", "std", "min", "max")
    if e.size == 0:
        return {f"{prefix}_{n}_{unit}": float("nan") for n in names}
    vals = (np.sqrt(np.mean(e**2)), e.mean(), np.median(e), e.std(), e.min(), e.max())
    return {f"{prefix}_{n}_{unit}": float(v) for n, v in zip(names, vals)}


def infer_vertical_axis(traj: Trajectory) -> int:
    """World axis pointing along gravity: 1 (y, down) for camera worlds, else 2 (z, up).

    KITTI ``poses/NN.txt`` live in ``cam0_first`` (x right, y down, z forward); OXTS, ENU
    and IMU worlds have z up. The choice is made from ``traj.world``: a name starting with
    ``"cam"`` means a camera world.
    """
    return 1 if traj.world.lower().startswith("cam") else 2


def planar_axes(vertical_axis: int) -> list[int]:
    """The two world axes of the ground plane (all but ``vertical_axis``)."""
    return [a for a in range(3) if a != vertical_axis]


# --------------------------------------------------------------------------- association
def associate_by_time(
    est: Trajectory, ref: Trajectory, max_diff_s: float = 0.01, offset_s: float = 0.0
) -> tuple[Trajectory, Trajectory]:
    """Pair poses with the nearest timestamps, as evo's ``sync.associate_trajectories``.

    Every pose of the shorter trajectory is matched to the nearest-in-time pose of the
    longer one (timestamps of ``ref`` shifted by ``offset_s``) when within ``max_diff_s``,
    by :func:`odofuse.core.timing.associate` (its one tie rule: the earlier partner wins a
    tie; pairs are one-to-one).

    Returns
    -------
    ``(est_sync, ref_sync)`` with equal lengths, each keeping its own timestamps.
    """
    t_est, t_ref = est.t_s, ref.t_s + offset_s
    est_short = len(est) <= len(ref)
    t_short, t_long = (t_est, t_ref) if est_short else (t_ref, t_est)
    i_short, i_long = associate(t_short, t_long, max_diff_s)
    if len(i_short) == 0:
        raise OdofuseError(
            f"associate_by_time: no timestamps match within {max_diff_s} s (offset {offset_s} s)"
        )
    i_est, i_ref = (i_short, i_long) if est_short else (i_long, i_short)
    return est.slice(i_est), ref.slice(i_ref)


def anchor_at_first(est: Trajectory, ref: Trajectory, max_diff_s: float = 0.02) -> Trajectory:
    """``est`` moved rigidly so that its pose at the time of ``ref``'s first pose equals it.

    A relative estimate (VO, dead reckoning) starts at the reference's first pose. When the
    reference's first poses cannot be trusted (records a logger filled in) and are left out
    of ``ref``, this anchors the estimate where the trusted reference begins instead:
    ``T' = T_ref[0] @ inv(T_est[k]) @ T_est`` with ``k`` the pose of ``est`` nearest in time
    to ``ref.t_s[0]``. The relative motion of ``est`` is unchanged.

    Parameters
    ----------
    est, ref : trajectories in the same world frame (``T_world_body``, (N, 4, 4)).
    max_diff_s : the largest time difference (s) accepted between the two poses.

    Raises
    ------
    OdofuseError : no pose of ``est`` within ``max_diff_s`` of ``ref``'s first.
    """
    k = int(np.argmin(np.abs(est.t_s - ref.t_s[0])))
    if abs(est.t_s[k] - ref.t_s[0]) > max_diff_s:
        raise OdofuseError(f"anchor_at_first: no pose within {max_diff_s} s of the "
                           f"reference's first time {ref.t_s[0]:.3f} s")
    A = ref.T_world_body[0] @ inv_T(est.T_world_body[k])
    return Trajectory(est.t_s, A @ est.T_world_body, est.world, est.body)


# --------------------------------------------------------------------------- alignment
def align_trajectory(
    est: Trajectory, ref: Trajectory, align: AlignMode = "se3", align_first_n: int | None = None
) -> tuple[Trajectory, Similarity]:
    """Express ``est`` in ``ref``'s world by the chosen alignment (evo's ``align``).

    Parameters
    ----------
    align : ``"none"``; ``"origin"`` (first est pose onto first ref pose, evo's
        ``align_origin``); ``"se3"`` or ``"sim3"`` (Umeyama on positions, evo's
        ``align(correct_scale=...)``).
    align_first_n : use only the first n poses for Umeyama (evo's ``n``); None = all.

    Returns
    -------
    The aligned estimate and the similarity applied (identity for ``"none"``).
    """
    check_pair(est, ref)
    if align == "none":
        sim = Similarity(np.eye(3), np.zeros(3), 1.0)
    elif align == "origin":
        T = ref.T_world_body[0] @ inv_T(est.T_world_body[0])
        sim = Similarity(T[:3, :3], T[:3, 3], 1.0)
    elif align in ("se3", "sim3"):
        n = len(est) if align_first_n is None else int(align_first_n)
        if n < 3:
            raise OdofuseError(f"align_trajectory: need >= 3 poses for {align}, got {n}")
        sim = umeyama(est.p_world_m[:n], ref.p_world_m[:n], with_scale=align == "sim3")
    else:
        raise OdofuseError(f"align_trajectory: unknown align {align!r} (none, origin, se3, sim3)")
    aligned = Trajectory(est.t_s, sim.apply(est.T_world_body), ref.world, est.body)
    return aligned, sim


# --------------------------------------------------------------------------- per-pose errors
def position_error_m(est: Trajectory, ref: Trajectory, axes: list[int] | None = None) -> np.ndarray:
    """(N,) norm of the position error ``p_est - p_ref`` (m), over ``axes`` (default all 3)."""
    check_pair(est, ref)
    d = est.p_world_m - ref.p_world_m
    if axes is not None:
        d = d[:, axes]
    return np.linalg.norm(d, axis=1)


def rotation_error_rad(est: Trajectory, ref: Trajectory) -> np.ndarray:
    """(N,) geodesic angle (rad) between ``R_est`` and ``R_ref`` (evo's APE rotation angle)."""
    check_pair(est, ref)
    return _angle_rad(np.swapaxes(est.R_world_body, -1, -2) @ ref.R_world_body)


def heading_error_rad(
    est: Trajectory, ref: Trajectory, vertical_axis: int | None = None
) -> np.ndarray:
    """(N,) signed heading error (rad) in [-pi, pi): twist about the world vertical axis.

    The world-frame error rotation ``R_est @ R_ref^T`` is split into a twist about the
    vertical axis and a swing (swing-twist decomposition); the twist angle is the heading
    error, independent of the body's axis convention (camera or IMU).
    """
    from scipy.spatial.transform import Rotation

    check_pair(est, ref)
    v_axis = infer_vertical_axis(ref) if vertical_axis is None else vertical_axis
    R_err = est.R_world_body @ np.swapaxes(ref.R_world_body, -1, -2)
    q_xyzw = Rotation.from_matrix(R_err).as_quat()
    twist = 2.0 * np.arctan2(q_xyzw[:, v_axis], q_xyzw[:, 3])
    return (twist + np.pi) % (2.0 * np.pi) - np.pi


# --------------------------------------------------------------------------- ATE
def ate(
    est: Trajectory,
    ref: Trajectory,
    align: AlignMode = "se3",
    align_first_n: int | None = None,
) -> dict[str, float]:
    """Absolute trajectory error (evo APE, translation part) after alignment.

    Returns
    -------
    ``ate_<align>_{rmse,mean,median,std,min,max}_m`` plus ``ate_<align>_rot_rmse_deg``
    (rotation angle of the aligned poses) and ``ate_<align>_scale`` (1 unless sim3).
    """
    aligned, sim = align_trajectory(est, ref, align, align_first_n)
    out = error_stats(position_error_m(aligned, ref), f"ate_{align}", "m")
    rot_deg = np.degrees(rotation_error_rad(aligned, ref))
    out[f"ate_{align}_rot_rmse_deg"] = float(np.sqrt(np.mean(rot_deg**2)))
    out[f"ate_{align}_scale"] = float(sim.scale)
    return out


# --------------------------------------------------------------------------- RPE
def _pairs_by_path(p_m: np.ndarray, delta_m: float) -> tuple[np.ndarray, np.ndarray]:
    """evo's ``filter_pairs_by_path`` (consecutive pairs): cut whenever the path since the
    last cut reaches ``delta_m``."""
    step = np.linalg.norm(np.diff(p_m, axis=0), axis=1)
    ids, acc = [0], 0.0
    for i, s in enumerate(step, start=1):
        acc += float(s)
        if acc >= delta_m:
            ids.append(i)
            acc = 0.0
    ids_a = np.asarray(ids)
    return ids_a[:-1], ids_a[1:]


def _pairs_by_path_all(p_m: np.ndarray, delta_m: float, tol_m: float
                       ) -> tuple[np.ndarray, np.ndarray]:
    """evo's ``filter_pairs_by_path`` with ``all_pairs=True``, vectorised."""
    dist = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(p_m, axis=0), axis=1))])
    i_all, j_all = [], []
    for i in range(len(dist) - 1):
        rest = dist[i + 1 :] - dist[i]
        k = int(np.argmin(np.abs(rest - delta_m)))
        if abs(rest[k] - delta_m) <= tol_m:
            i_all.append(i)
            j_all.append(i + 1 + k)
    return np.asarray(i_all, dtype=int), np.asarray(j_all, dtype=int)


def rpe(
    est: Trajectory,
    ref: Trajectory,
    delta: float = 1,
    delta_unit: Literal["frames", "m"] = "frames",
    all_pairs: bool = False,
    pairs_from_reference: bool = False,
    rel_delta_tol: float = 0.1,
) -> dict[str, np.ndarray]:
    """Relative pose error as evo's ``metrics.RPE``.

    ``E_ij = inv(inv(ref_i) ref_j) @ (inv(est_i) est_j)``; pairs ``(i, j)`` every ``delta``
    frames (``i = 0, delta, 2 delta, ...``; with ``all_pairs`` every ``i``), or by travelled
    distance ``delta`` metres along the estimate (evo's default) or the reference
    (``pairs_from_reference``).

    Returns
    -------
    ``{"i": (M,), "j": (M,), "trans_m": (M,) ||t(E)||, "rot_rad": (M,) angle(E)}``.
    """
    check_pair(est, ref)
    if delta <= 0:
        raise OdofuseError(f"rpe: delta must be > 0, got {delta}")
    n = len(est)
    if delta_unit == "frames":
        d = int(delta)
        i = np.arange(0, n - d) if all_pairs else np.arange(0, n, d)[:-1]
        i = i[i + d < n]
        j = i + d
    elif delta_unit == "m":
        p = (ref if pairs_from_reference else est).p_world_m
        if all_pairs:
            i, j = _pairs_by_path_all(p, float(delta), float(delta) * rel_delta_tol)
        else:
            i, j = _pairs_by_path(p, float(delta))
    else:
        raise OdofuseError(f"rpe: unknown delta_unit {delta_unit!r} (frames, m)")
    T_est, T_ref = est.T_world_body, ref.T_world_body
    E = inv_T(inv_T(T_ref[i]) @ T_ref[j]) @ (inv_T(T_est[i]) @ T_est[j])
    return {
        "i": i,
        "j": j,
        "trans_m": np.linalg.norm(E[:, :3, 3], axis=1),
        "rot_rad": _angle_rad(E[:, :3, :3]) if len(E) else np.zeros(0),
    }


# --------------------------------------------------------------------------- drift
def drift_pct(est: Trajectory, ref: Trajectory) -> float:
    """End-point drift: ``||p_est[-1] - p_ref[-1]||`` after origin alignment, in % of the
    reference path length (NaN for a zero-length reference)."""
    aligned, _ = align_trajectory(est, ref, "origin")
    length = ref.path_length_m()
    if length <= 0:
        return float("nan")
    return float(np.linalg.norm(aligned.p_world_m[-1] - ref.p_world_m[-1]) / length * 100.0)
