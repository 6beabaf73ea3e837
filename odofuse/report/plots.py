"""Run-report plots as PNG bytes (matplotlib ``Figure`` objects, Agg, no pyplot).

Every function returns reproducible PNG bytes. Trajectories not index-aligned with the
ground truth are associated by time (:func:`odofuse.core.metrics.associate_by_time`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from odofuse.core.metrics import (
    associate_by_time,
    heading_error_rad,
    infer_vertical_axis,
    position_error_m,
)
from odofuse.core.types import Trajectory
from odofuse.errors import OdofuseError
from odofuse.report._render import figure_png, new_figure

__all__ = [
    "paired_with_ground_truth",
    "plot_error_histograms",
    "plot_heading_error",
    "plot_particle_spread",
    "plot_position_error",
    "plot_spread",
    "plot_trajectories_top",
]

_AXIS = "xyz"
_GT_STYLE = {
    "color": "black",
    "linewidth": 1.5,
    "linestyle": "--",
    "label": "ground truth",
    "zorder": 10,
}


def _colour(i: int) -> str:
    return f"C{i % 10}"


def paired_with_ground_truth(
    trajectories: Mapping[str, Trajectory], ground_truth: Trajectory
) -> dict[str, tuple[Trajectory, Trajectory]]:
    """``{model: (est, gt)}`` index-associated; a model that cannot be paired is left out."""
    out = {}
    for name, traj in trajectories.items():
        if len(traj) == len(ground_truth) and np.allclose(traj.t_s, ground_truth.t_s, atol=1e-6):
            out[name] = (traj, ground_truth)
            continue
        try:
            out[name] = associate_by_time(traj, ground_truth, max_diff_s=0.02)
        except OdofuseError:
            continue
    return out


def plot_trajectories_top(
    trajectories: Mapping[str, Trajectory],
    ground_truth: Trajectory | None,
    vertical_axis: int | None = None,
) -> bytes:
    """Top view (ground plane) of every model's trajectory against the ground truth."""
    first = ground_truth if ground_truth is not None else next(iter(trajectories.values()))
    v = infer_vertical_axis(first) if vertical_axis is None else vertical_axis
    a, b = (k for k in range(3) if k != v)
    with new_figure(8, 7) as fig:
        ax = fig.add_subplot()
        if ground_truth is not None:
            p = ground_truth.p_world_m
            ax.plot(p[:, a], p[:, b], **_GT_STYLE)
        for i, (name, traj) in enumerate(trajectories.items()):
            p = traj.p_world_m
            ax.plot(p[:, a], p[:, b], color=_colour(i), linewidth=1.2, label=name)
            ax.plot(p[:1, a], p[:1, b], "o", color=_colour(i), markersize=4)
        ax.set_xlabel(f"{_AXIS[a]} (m)")
        ax.set_ylabel(f"{_AXIS[b]} (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=9)
        ax.set_title(f"Top view ({first.world} frame)")
        return figure_png(fig)


def plot_position_error(pairs: Mapping[str, tuple[Trajectory, Trajectory]]) -> bytes:
    """Position error norm (m) over time, one line per model."""
    with new_figure(9, 4.5) as fig:
        ax = fig.add_subplot()
        for i, (name, (est, gt)) in enumerate(pairs.items()):
            ax.plot(
                gt.t_s - gt.t_s[0],
                position_error_m(est, gt),
                color=_colour(i),
                linewidth=1.0,
                label=name,
            )
        ax.set_xlabel("time (s)")
        ax.set_ylabel("position error (m)")
        ax.set_yscale("symlog", linthresh=0.1)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=9)
        ax.set_title("Position error over time")
        return figure_png(fig)


def plot_heading_error(
    pairs: Mapping[str, tuple[Trajectory, Trajectory]], vertical_axis: int | None = None
) -> bytes:
    """Signed heading error (deg) over time, one line per model."""
    with new_figure(9, 4.5) as fig:
        ax = fig.add_subplot()
        for i, (name, (est, gt)) in enumerate(pairs.items()):
            err = np.degrees(heading_error_rad(est, gt, vertical_axis))
            ax.plot(gt.t_s - gt.t_s[0], err, color=_colour(i), linewidth=1.0, label=name)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("heading error (deg)")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=9)
        ax.set_title("Heading error over time")
        return figure_png(fig)


def plot_error_histograms(pairs: Mapping[str, tuple[Trajectory, Trajectory]]) -> bytes:
    """Histograms of the position error (m) per model (one panel each)."""
    n = max(len(pairs), 1)
    cols = min(n, 3)
    rows = int(np.ceil(n / cols))
    with new_figure(4 * cols, 3.2 * rows) as fig:
        axes = fig.subplots(rows, cols, squeeze=False).ravel()
        for i, (name, (est, gt)) in enumerate(pairs.items()):
            err = position_error_m(est, gt)
            axes[i].hist(err, bins=40, color=_colour(i), alpha=0.85)
            axes[i].axvline(
                float(np.sqrt(np.mean(err**2))),
                color="black",
                linestyle="--",
                linewidth=1,
                label="RMS",
            )
            axes[i].set_title(name, fontsize=10)
            axes[i].set_xlabel("position error (m)")
            axes[i].legend(fontsize=8)
        for ax in axes[len(pairs) :]:
            ax.set_axis_off()
        fig.suptitle("Position error histograms")
        return figure_png(fig)


def plot_spread(
    spreads: Mapping[str, np.ndarray],
    trajectories: Mapping[str, Trajectory],
    ylabel: str,
    title: str,
) -> bytes:
    """An estimator's own uncertainty over time, one line per model (and per axis).

    ``spreads[model]`` is (N,) or (N, k) (m); its time axis is ``trajectories[model].t_s``
    when the lengths agree, else the step index. ``ylabel``/``title`` say what the spread is
    (:func:`plot_particle_spread`: a particle cloud's).
    """
    with new_figure(9, 4.5) as fig:
        ax = fig.add_subplot()
        xlabel = "step"
        for i, (name, spread) in enumerate(spreads.items()):
            s = np.asarray(spread, dtype=float)
            s = s[:, None] if s.ndim == 1 else s.reshape(len(s), -1)
            traj = trajectories.get(name)
            if traj is not None and len(traj) == len(s):
                t, xlabel = traj.t_s - traj.t_s[0], "time (s)"
            else:
                t = np.arange(len(s), dtype=float)
            for k in range(s.shape[1]):
                label = name if s.shape[1] == 1 else f"{name} [{k}]"
                ax.plot(
                    t,
                    s[:, k],
                    color=_colour(i),
                    linewidth=1.0,
                    label=label,
                    linestyle=("-", "--", ":", "-.")[k % 4],
                )
        ax.set_xlabel(xlabel)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        if spreads:
            ax.legend(loc="best", fontsize=9)
        ax.set_title(title)
        return figure_png(fig)


def plot_particle_spread(
    spreads: Mapping[str, np.ndarray], trajectories: Mapping[str, Trajectory]
) -> bytes:
    """Spread of each particle cloud over time (:func:`plot_spread`).

    ``spreads[model]`` is (N,) or (N, k) (e.g. the std of the particles per axis, m).
    """
    return plot_spread(spreads, trajectories, "particle spread (m)", "Particle cloud spread")
