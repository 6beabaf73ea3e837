"""The thesis's figures (Tables 4-7) and the position RMS over the frames every model has.

Pure numpy/scipy, no I/O; pairs associated by index as in :mod:`odofuse.core.metrics`.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TypeVar

import numpy as np

from odofuse.core.geometry import inv_T, so3_log
from odofuse.core.metrics import check_pair, heading_error_rad, infer_vertical_axis, planar_axes
from odofuse.core.types import Trajectory

__all__ = ["common_frame_rms", "thesis_metrics"]

_K = TypeVar("_K")


def _pooled_std(d: np.ndarray) -> float:
    """sqrt of the mean over axes of the per-axis variance of (N, k) errors."""
    return float(np.sqrt(np.mean(np.var(d, axis=0)))) if len(d) else float("nan")


def common_frame_rms(
    pairs: Mapping[_K, tuple[Trajectory, Trajectory]],
) -> tuple[dict[_K, float], int]:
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
        check_pair(est, ref)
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
    check_pair(est, ref)
    v_axis = infer_vertical_axis(ref) if vertical_axis is None else vertical_axis
    plane = planar_axes(v_axis)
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
