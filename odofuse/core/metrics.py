"""Trajectory error metrics (pure numpy/scipy, no I/O).

The estimate ``est`` and the reference ``ref`` are :class:`~odofuse.core.types.Trajectory`
objects in the same frames, associated by index (pose ``i`` of one belongs to pose ``i`` of
the other); :func:`associate_by_time` builds such a pair from timestamps, like evo's
``sync.associate_trajectories``.

Definitions follow evo 1.38 (ATE = evo's APE on the translation part, RPE with
``E = inv(inv(ref_i) ref_j) @ (inv(est_i) est_j)``) and the KITTI odometry devkit
(``evaluate_odometry.cpp``). Every key returned carries its unit.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

import numpy as np

from odofuse.core._align import Similarity, umeyama
from odofuse.core.geometry import inv_T, so3_log
from odofuse.core.timing import associate
from odofuse.core.types import Trajectory
from odofuse.errors import OdofuseError

__all__ = [
    "AlignMode",
    "KITTI_SEGMENT_LENGTHS_M",
    "KittiSegmentErrors",
    "Similarity",
    "align_trajectory",
    "anchor_at_first",
    "associate_by_time",
    "ate",
    "common_frame_rms",
    "drift_pct",
    "error_stats",
    "heading_error_rad",
    "infer_vertical_axis",
    "kitti_segment_errors",
    "position_error_m",
    "rotation_error_rad",
    "rpe",
    "standard_metrics",
    "three_cornered_hat",
    "thesis_metrics",
    "truth_quality",
    "MetricsParams",
    "POSITION_KEYS",
]

AlignMode = Literal["none", "origin", "se3", "sim3"]
KITTI_SEGMENT_LENGTHS_M: tuple[float, ...] = (100, 200, 300, 400, 500, 600, 700, 800)
POSITION_KEYS: frozenset[str] = frozenset(
    ["n_poses", "path_length_m", "ate_rmse_m", "ate_mean_m", "ate_median_m", "ate_max_m",
     "ate_rmse_2d_m", "position_rms_m", "position_rms_2d_m", "position_err_std_m",
     "position_err_std_2d_m"]
    + [f"ate_{a}_{s}_m" for a in ("se3", "sim3")
       for s in ("rmse", "mean", "median", "std", "min", "max", "rmse_2d")]
    + ["ate_se3_scale", "ate_sim3_scale"])
"""The keys of :func:`standard_metrics` that depend on the reference's positions alone
(its orientation enters no other: the RPE and KITTI segment errors compare motions in the
reference's body frame, the origin alignment and drift turn by its first attitude)."""


# --------------------------------------------------------------------------- helpers
def _check_pair(est: Trajectory, ref: Trajectory) -> None:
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


def _planar_axes(vertical_axis: int) -> list[int]:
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
    _check_pair(est, ref)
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
    _check_pair(est, ref)
    d = est.p_world_m - ref.p_world_m
    if axes is not None:
        d = d[:, axes]
    return np.linalg.norm(d, axis=1)


def rotation_error_rad(est: Trajectory, ref: Trajectory) -> np.ndarray:
    """(N,) geodesic angle (rad) between ``R_est`` and ``R_ref`` (evo's APE rotation angle)."""
    _check_pair(est, ref)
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

    _check_pair(est, ref)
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
    _check_pair(est, ref)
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


# --------------------------------------------------------------------------- KITTI devkit
@dataclass(frozen=True)
class KittiSegmentErrors:
    """Per-segment errors of the KITTI odometry devkit (``calcSequenceErrors``).

    Attributes
    ----------
    first_frame, last_frame : (M,) segment ends (indices).
    length_m : (M,) nominal segment length (m).
    t_err_per_m : (M,) translation error / length (m/m).
    r_err_rad_per_m : (M,) rotation error / length (rad/m).
    speed_mps : (M,) ``len / (0.1 * num_frames)`` as the devkit (10 Hz assumed).
    """

    first_frame: np.ndarray
    last_frame: np.ndarray
    length_m: np.ndarray
    t_err_per_m: np.ndarray
    r_err_rad_per_m: np.ndarray
    speed_mps: np.ndarray
    precision: Literal["float32", "float64"] = "float32"

    def _mean(self, err: np.ndarray) -> float:
        if not len(err):
            return float("nan")
        if self.precision == "float32":  # saveStats: float sum, float division
            return float(np.cumsum(err, dtype=np.float32)[-1] / np.float32(len(err)))
        return float(np.mean(err))

    @property
    def t_err_pct(self) -> float:
        """Mean translation error over all segments, % (NaN without segments)."""
        return self._mean(self.t_err_per_m) * 100.0

    @property
    def r_err_deg_per_100m(self) -> float:
        """Mean rotation error over all segments, deg per 100 m (NaN without segments)."""
        return self._mean(self.r_err_rad_per_m) * 100.0 * 180.0 / np.pi

    def by_length(self) -> dict[float, tuple[float, float]]:
        """``{length_m: (t_err_pct, r_err_deg_per_100m)}`` averaged per segment length."""
        out = {}
        for L in np.unique(self.length_m):
            m = self.length_m == L
            out[float(L)] = (
                float(self.t_err_per_m[m].mean() * 100.0),
                float(self.r_err_rad_per_m[m].mean() * 100.0 * 180.0 / np.pi),
            )
        return out


def _devkit_distances_f32(p_m: np.ndarray) -> np.ndarray:
    """``trajectoryDistances``: cumulative path length in C ``float``, op for op as the
    devkit (``float dx = ...; dist[i-1] + sqrt(dx*dx + dy*dy + dz*dz)``)."""
    d = (p_m[:-1] - p_m[1:]).astype(np.float32)
    step = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1] + d[:, 2] * d[:, 2])
    return np.concatenate([np.zeros(1, np.float32), np.cumsum(step, dtype=np.float32)])


def kitti_segment_errors(
    est: Trajectory,
    ref: Trajectory,
    lengths_m: tuple[float, ...] = KITTI_SEGMENT_LENGTHS_M,
    step_size: int = 10,
    precision: Literal["float32", "float64"] = "float32",
) -> KittiSegmentErrors:
    """Segment errors exactly as the KITTI devkit's ``evaluate_odometry.cpp``.

    For every ``first_frame = 0, 10, 20, ...`` and every length, ``last_frame`` is the
    first frame whose accumulated reference distance (C ``float``, as the devkit) exceeds
    ``dist[first] + len``; the error pose is ``inv(inv(est_a) est_b) @ (inv(ref_a) ref_b)``
    (the devkit's order; its inverse has the same angle and translation norm), rotation error
    ``acos(clip(0.5 (trace(R) - 1), -1, 1))``, translation error ``||t||``, both divided by
    ``len``. Segments whose end falls past the last frame are skipped.

    ``precision="float32"`` (default) reproduces the devkit's C ``float`` arithmetic of the
    per-segment errors and of the final average (``saveStats``), so the numbers equal the
    devkit's to float rounding; ``"float64"`` computes them in double (``acos`` in float
    near 1 is only good to about 3e-4 rad, so double is more accurate: the two differ by
    about 0.03 % on KITTI 00). Segment selection always uses the devkit's float distances.
    """
    _check_pair(est, ref)
    dist = _devkit_distances_f32(ref.p_world_m)
    first = np.arange(0, len(ref), step_size)
    lens32 = np.asarray(lengths_m, dtype=np.float32)
    thr = dist[first][:, None] + lens32[None, :]  # float + float in float, as the devkit
    last = np.searchsorted(dist, thr, side="right")  # first index with dist > thr
    a, li = np.nonzero(last < len(ref))
    fa, lb = first[a], last[a, li]
    length = lens32[li].astype(float)
    T_est, T_ref = est.T_world_body, ref.T_world_body
    # general inverses (Matrix::inv), as the devkit: file poses are not exactly orthonormal
    d_ref = np.linalg.inv(T_ref[fa]) @ T_ref[lb]
    d_est = np.linalg.inv(T_est[fa]) @ T_est[lb]
    E = np.linalg.inv(d_est) @ d_ref
    if precision == "float32":
        r_err, t_err = _devkit_errors_f32(E)
        t_per_m = (t_err / lens32[li]).astype(float)
        r_per_m = (r_err / lens32[li]).astype(float)
    elif precision == "float64":
        cos = 0.5 * (E[:, 0, 0] + E[:, 1, 1] + E[:, 2, 2] - 1.0)
        t_per_m = np.linalg.norm(E[:, :3, 3], axis=1) / length
        r_per_m = np.arccos(np.clip(cos, -1.0, 1.0)) / length
    else:
        raise OdofuseError(f"kitti_segment_errors: precision {precision!r} (float32, float64)")
    return KittiSegmentErrors(
        first_frame=fa,
        last_frame=lb,
        length_m=length,
        t_err_per_m=t_per_m,
        r_err_rad_per_m=r_per_m,
        speed_mps=length / (0.1 * (lb - fa + 1)),
        precision=precision,
    )


def _devkit_errors_f32(E: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``rotationError`` / ``translationError`` of the devkit in C ``float``: (M,) each."""
    a, b, c = (E[:, k, k].astype(np.float32) for k in range(3))
    d = (0.5 * ((a + b + c).astype(float) - 1.0)).astype(np.float32)
    r_err = np.arccos(np.clip(d, np.float32(-1.0), np.float32(1.0)))
    dx, dy, dz = (E[:, k, 3].astype(np.float32) for k in range(3))
    t_err = np.sqrt(dx * dx + dy * dy + dz * dz)
    return r_err, t_err


# --------------------------------------------------------------------------- drift
def drift_pct(est: Trajectory, ref: Trajectory) -> float:
    """End-point drift: ``||p_est[-1] - p_ref[-1]||`` after origin alignment, in % of the
    reference path length (NaN for a zero-length reference)."""
    aligned, _ = align_trajectory(est, ref, "origin")
    length = ref.path_length_m()
    if length <= 0:
        return float("nan")
    return float(np.linalg.norm(aligned.p_world_m[-1] - ref.p_world_m[-1]) / length * 100.0)


# --------------------------------------------------------------------------- thesis rows
def _pooled_std(d: np.ndarray) -> float:
    """sqrt of the mean over axes of the per-axis variance of (N, k) errors."""
    return float(np.sqrt(np.mean(np.var(d, axis=0)))) if len(d) else float("nan")


def common_frame_rms(
    pairs: Mapping[str, tuple[Trajectory, Trajectory]],
) -> tuple[dict[str, float], int]:
    """Position RMS of every model over the reference poses that all of them have.

    Models cover different frames (GPS alone has no pose where the receiver had no fix;
    a fused model has one everywhere), and an RMS over fewer, easier frames is not
    comparable with one over all of them. This takes the reference timestamps present in
    every associated pair and the RMS of ``||p_est - p_ref||`` over those alone.

    Parameters
    ----------
    pairs : ``{model: (est, ref)}``, each pair already associated (equal lengths), the
        ``ref`` poses drawn from one reference trajectory (their timestamps compared exactly).

    Returns
    -------
    ``({model: rms_m}, n_common)``; every RMS NaN when no timestamp is common.
    """
    if not pairs:
        return {}, 0
    common = None
    for est, ref in pairs.values():
        _check_pair(est, ref)
        common = ref.t_s if common is None else np.intersect1d(common, ref.t_s)
    assert common is not None  # pairs is not empty
    out = {}
    for model, (est, ref) in pairs.items():
        sel = np.isin(ref.t_s, common)
        d = est.p_world_m[sel] - ref.p_world_m[sel]
        out[model] = float(np.sqrt(np.mean(np.sum(d**2, axis=1)))) if sel.any() else float("nan")
    return out, int(len(common))


def thesis_metrics(
    est: Trajectory, ref: Trajectory, vertical_axis: int | None = None
) -> dict[str, float]:
    """The thesis's numbers (Tables 4-7) on index-associated poses, no alignment.

    - ``position_rms_m``: RMS of ``||p_est - p_ref||`` (Table 6);
    - ``orientation_rms_rad``: RMS of the geodesic angle between ``R_est`` and ``R_ref``
      (Table 7);
    - ``position_err_std_m``: std of the position error, pooled over the three axes,
      ``sqrt(mean_k var(p_est,k - p_ref,k))`` (Table 4);
    - ``orientation_err_std_rad``: same for the rotation-vector error
      ``log(R_ref^T R_est)`` (Table 5);
    - ``position_step_err_std_m`` / ``orientation_step_err_std_rad``: the same stds of the
      per-step (delta = 1 frame) relative error, the thesis's "per step" reading;
    - ``heading_rms_rad`` / ``heading_err_std_rad``; 2-D variants on the ground plane
      (``position_rms_2d_m``, ``position_err_std_2d_m``).
    """
    _check_pair(est, ref)
    v_axis = infer_vertical_axis(ref) if vertical_axis is None else vertical_axis
    plane = _planar_axes(v_axis)
    d_p = est.p_world_m - ref.p_world_m
    rv = so3_log(np.swapaxes(ref.R_world_body, -1, -2) @ est.R_world_body)
    ang = np.linalg.norm(rv, axis=1)
    head = heading_error_rad(est, ref, v_axis)
    out = {
        "position_rms_m": float(np.sqrt(np.mean(np.sum(d_p**2, axis=1)))),
        "position_rms_2d_m": float(np.sqrt(np.mean(np.sum(d_p[:, plane] ** 2, axis=1)))),
        "orientation_rms_rad": float(np.sqrt(np.mean(ang**2))),
        "heading_rms_rad": float(np.sqrt(np.mean(head**2))),
        "position_err_std_m": _pooled_std(d_p),
        "position_err_std_2d_m": _pooled_std(d_p[:, plane]),
        "orientation_err_std_rad": _pooled_std(rv),
        "heading_err_std_rad": float(np.std(head)),
    }
    if len(est) > 1:
        T_est, T_ref = est.T_world_body, ref.T_world_body
        E = inv_T(inv_T(T_ref[:-1]) @ T_ref[1:]) @ (inv_T(T_est[:-1]) @ T_est[1:])
        out["position_step_err_std_m"] = _pooled_std(E[:, :3, 3])
        out["orientation_step_err_std_rad"] = _pooled_std(so3_log(E[:, :3, :3]))
    else:
        out["position_step_err_std_m"] = out["orientation_step_err_std_rad"] = float("nan")
    return out


# --------------------------------------------------------------------------- all together
def standard_metrics(
    est: Trajectory, ref: Trajectory, vertical_axis: int | None = None,
    rpe_delta_frames: int = 1,
    kitti_lengths_m: tuple[float, ...] = KITTI_SEGMENT_LENGTHS_M,
    orientation: bool = True,
) -> dict[str, float]:
    """Every headline metric of one index-associated pair, keys with units.

    Keys: ``ate_rmse_m`` (no alignment: both in the same world), ``ate_mean_m``,
    ``ate_median_m``, ``ate_max_m``; ``ate_se3_*``, ``ate_sim3_*`` (Umeyama),
    ``ate_origin_rmse_m``; ``ate_rmse_2d_m`` / ``ate_se3_rmse_2d_m`` (ground plane);
    ``rpe_trans_rmse_m``, ``rpe_rot_rmse_deg`` (delta = ``rpe_delta_frames`` frames, evo's
    RPE); ``kitti_t_err_pct``, ``kitti_r_err_deg_per_100m`` over segments of
    ``kitti_lengths_m`` (the devkit's 100-800 m; NaN when the reference path is shorter than
    the shortest); ``drift_pct``; ``path_length_m``; ``n_poses``;
    ``heading_end_error_deg`` (absolute heading error at the last pose,
    :func:`heading_error_rad`: what a drive ends with); and :func:`thesis_metrics`.
    Alignments that are impossible (< 3 poses, collinear) give NaN.
    ``orientation=False`` (a reference of positions only: its rotations are not a truth)
    keeps the :data:`POSITION_KEYS` alone.
    """
    _check_pair(est, ref)
    v_axis = infer_vertical_axis(ref) if vertical_axis is None else vertical_axis
    plane = _planar_axes(v_axis)
    out: dict[str, float] = {"n_poses": float(len(est)), "path_length_m": ref.path_length_m()}
    e_none = position_error_m(est, ref)
    out["ate_rmse_m"] = float(np.sqrt(np.mean(e_none**2)))
    out["ate_mean_m"], out["ate_median_m"] = float(e_none.mean()), float(np.median(e_none))
    out["ate_max_m"] = float(e_none.max())
    out["ate_rmse_2d_m"] = float(np.sqrt(np.mean(position_error_m(est, ref, plane) ** 2)))
    out["ate_origin_rmse_m"] = ate(est, ref, "origin")["ate_origin_rmse_m"]
    for mode in ("se3", "sim3"):
        try:
            res = ate(est, ref, mode)
            aligned, _ = align_trajectory(est, ref, mode)
            e2d = position_error_m(aligned, ref, plane)
            res[f"ate_{mode}_rmse_2d_m"] = float(np.sqrt(np.mean(e2d**2)))
        except OdofuseError:
            res = {k: float("nan") for k in error_stats(np.zeros(0), f"ate_{mode}", "m")}
            for k in ("rot_rmse_deg", "scale", "rmse_2d_m"):
                res[f"ate_{mode}_{k}"] = float("nan")
        out.update(res)
    if len(est) > rpe_delta_frames:
        r = rpe(est, ref, int(rpe_delta_frames), "frames")
        out["rpe_trans_rmse_m"] = float(np.sqrt(np.mean(r["trans_m"] ** 2)))
        out["rpe_rot_rmse_deg"] = float(np.degrees(np.sqrt(np.mean(r["rot_rad"] ** 2))))
    else:
        out["rpe_trans_rmse_m"] = out["rpe_rot_rmse_deg"] = float("nan")
    seg = kitti_segment_errors(est, ref, tuple(float(x) for x in kitti_lengths_m))
    out["kitti_t_err_pct"] = seg.t_err_pct
    out["kitti_r_err_deg_per_100m"] = seg.r_err_deg_per_100m
    out["drift_pct"] = drift_pct(est, ref)
    out.update(thesis_metrics(est, ref, v_axis))
    end = slice(-1, None)  # the last pose alone
    out["heading_end_error_deg"] = float(np.degrees(abs(
        heading_error_rad(est.slice(end), ref.slice(end), v_axis)[0])))
    if not orientation:
        return {k: v for k, v in out.items() if k in POSITION_KEYS}
    return out


@dataclass(frozen=True)
class MetricsParams:
    """Evaluation settings: the RPE frame delta, the KITTI segment lengths (m), and what is
    done with the truth of records a logger filled in (``"drop"``: not scored, a relative
    model anchored at the first real truth; ``"keep"``: scored as the dataset gives it, the
    KITTI benchmark's way)."""

    rpe_delta_frames: int = 1
    kitti_lengths_m: tuple[float, ...] = KITTI_SEGMENT_LENGTHS_M
    filled_truth: str = "drop"

    def __post_init__(self) -> None:
        if self.filled_truth not in ("drop", "keep"):
            raise OdofuseError(f"metrics.filled_truth: 'drop' or 'keep', got "
                               f"{self.filled_truth!r}")
        if int(self.rpe_delta_frames) < 1:
            raise OdofuseError(f"metrics.rpe_delta_frames: must be >= 1, got "
                               f"{self.rpe_delta_frames}")
        lengths = tuple(float(x) for x in self.kitti_lengths_m)
        if not lengths or not all(np.isfinite(x) and x > 0 for x in lengths):
            raise OdofuseError(f"metrics.kitti_lengths_m: positive lengths needed, got "
                               f"{list(self.kitti_lengths_m)}")
        object.__setattr__(self, "kitti_lengths_m", lengths)


def truth_quality(pos_accuracy_m: np.ndarray | None, poor_m: float = 1.0) -> dict[str, float]:
    """How far the reference itself can be trusted: the OXTS's own position accuracy.

    KITTI's ground truth is the OXTS RT3003 solution, RTK-grade only while it has RTK; its
    ``pos_accuracy`` field says how good it is per record (metres; tens of metres where the
    solution is poor). An estimate is not "wrong" by less than that, so metrics report it
    beside the errors instead of trusting such a reference.

    Parameters
    ----------
    pos_accuracy_m : (N,) the reference's position accuracy per pose (m), NaN where
        unknown (records the logger filled in), or None when the dataset has none.
    poor_m : accuracy above which a pose's reference counts as poor.

    Returns
    -------
    ``truth_pos_accuracy_max_m``, ``truth_pos_accuracy_median_m``, ``truth_poor_pct``
    (percentage of poses above ``poor_m``) and ``n_truth_poor_frames`` (how many); NaN for
    all when unknown.
    """
    keys = ("truth_pos_accuracy_max_m", "truth_pos_accuracy_median_m", "truth_poor_pct",
            "n_truth_poor_frames")
    acc = None if pos_accuracy_m is None else np.asarray(pos_accuracy_m, dtype=float)
    if acc is None or not np.isfinite(acc).any():
        return {k: float("nan") for k in keys}
    a = acc[np.isfinite(acc)]
    poor = a > poor_m
    return dict(zip(keys, (float(a.max()), float(np.median(a)), 100.0 * float(poor.mean()),
                           float(poor.sum()))))


# ------------------------------------------------------- errors without a reference

def three_cornered_hat(msd_xa: float, msd_xb: float, msd_ab: float) -> float:
    """Error variance of estimator X from the mean squared differences of three estimators.

    With independent zero-mean errors of variances ``s_x, s_a, s_b``, ``msd_xa = s_x + s_a``
    and so on, hence ``s_x = (msd_xa + msd_xb - msd_ab) / 2`` (the "three-cornered hat" of
    clock comparison). Correlated errors of X and A or B make it too small; a negative value
    (noise in the differences) is returned as 0.

    Parameters
    ----------
    msd_xa, msd_xb, msd_ab : mean squared differences X-A, X-B, A-B (any one unit squared),
        e.g. the mean of ``rpe(est_x, est_a)["trans_m"] ** 2`` over one-frame pairs.

    Returns
    -------
    Estimated variance of X's error, in the same unit squared, >= 0.
    """
    return max(0.0, 0.5 * (float(msd_xa) + float(msd_xb) - float(msd_ab)))
