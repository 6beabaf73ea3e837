"""Is VO's direction of travel biased, and is the car's own direction along the IMU's axis?

Two measurements behind VO's boresight states (``fusion.joint.vo.bore_*``,
``docs/joint_filter.md``, decision 0021):

1. For each stereo drive of ``benchmarks/bench_fusion_drives.py`` (the pipeline up to
   ``vo``, shared cache): VO's per-frame direction of travel in cam0 against the truth's,
   the distance-weighted mean of ``atan2(t_x, t_z)`` (yaw, about cam0's y axis) and of the
   pitch ``atan2(-t_y, t_z)``, for VO and for the truth, and VO's distance scale. A steady
   yaw offset is what a boresight state would learn.
2. For each KITTI raw drive with OXTS under ``--data``/raw: the angle of the OXTS's own
   velocity against its heading, ``atan2(vl, vf)`` (its forward and leftward velocity,
   positive to the left), the median over straight road (vf > 5 m/s, |wu| < 0.02 rad/s).
   The non-holonomic constraint assumes it zero; the boresight learns VO's direction
   against that assumption.

    python experiments/vo_direction_bias.py
    python experiments/vo_direction_bias.py --drives raw0039,raw0001 --no-oxts
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))
sys.path.insert(0, str(REPO / "experiments"))

from _vo_runs import add_drive_options, vo_runs  # noqa: E402


def travel_direction_deg(T_world_cam0: np.ndarray, min_step_m: float = 0.2
                         ) -> tuple[float, float, float]:
    """Distance-weighted mean yaw and pitch (deg) of the per-frame direction of travel in
    the previous cam0 frame (x right, y down, z forward), and the path length (m) of the
    steps longer than ``min_step_m``."""
    from odofuse.core.geometry import relative_T

    t = relative_T(T_world_cam0)[:, :3, 3]
    d = np.linalg.norm(t, axis=1)
    m = d > min_step_m
    yaw = np.degrees(np.arctan2(t[m, 0], t[m, 2]))
    pitch = np.degrees(np.arctan2(-t[m, 1], np.hypot(t[m, 0], t[m, 2])))
    return (float(np.average(yaw, weights=d[m])), float(np.average(pitch, weights=d[m])),
            float(d[m].sum()))


def oxts_side_angle_deg(oxts_dir: Path) -> tuple[float, int] | None:
    """Median angle (deg, positive left) of the OXTS velocity against its heading on
    straight road, and the number of records it is over; None when fewer than 10."""
    from odofuse.io.kitti import OXTS_FIELDS, read_oxts

    rec = read_oxts(oxts_dir)
    col = {name: k for k, name in enumerate(OXTS_FIELDS)}
    vf, vl, wu = rec[:, col["vf"]], rec[:, col["vl"]], rec[:, col["wu"]]
    straight = (vf > 5.0) & (np.abs(wu) < 0.02)
    if straight.sum() < 10:
        return None
    return float(np.median(np.degrees(np.arctan2(vl[straight], vf[straight])))), int(
        straight.sum())


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_drive_options(ap)
    ap.add_argument("--no-oxts", action="store_true", help="skip the OXTS side angles")
    args = ap.parse_args(argv)
    print("| drive | VO yaw deg | truth yaw deg | VO - truth yaw | VO - truth pitch | "
          "VO scale |")
    print("|---|---:|---:|---:|---:|---:|")
    for drive, arts in vo_runs(args):
        vo = arts["vo"].trajectory.T_world_body
        gt = arts["dataset"].require_ground_truth().T_world_body
        n = min(len(vo), len(gt))
        y_vo, p_vo, d_vo = travel_direction_deg(vo[:n])
        y_gt, p_gt, d_gt = travel_direction_deg(gt[:n])
        print(f"| {drive.name} | {y_vo:.3f} | {y_gt:.3f} | {y_vo - y_gt:+.3f} | "
              f"{p_vo - p_gt:+.3f} | {d_vo / d_gt:.4f} |")
    if args.no_oxts:
        return 0
    raw = args.data.resolve() / "raw"
    print("\n| raw drive | straight records | OXTS velocity against its heading, deg (left +) |")
    print("|---|---:|---:|")
    for day in sorted(p for p in raw.glob("20*") if p.is_dir()):
        for d in sorted(day.glob(f"{day.name}_drive_*_sync")):
            drive = d.name.split("_drive_")[1].split("_")[0]
            if not (d / "oxts" / "data").is_dir():
                continue
            got = oxts_side_angle_deg(d / "oxts")
            if got is not None:
                print(f"| {day.name}_{drive} | {got[1]} | {got[0]:+.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
