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
3. For the KITTI drives of the first table, the same OXTS angles over the drive's frames
   (speed-weighted, every record faster than 1 m/s, sideways and up) and VO's offset plus
   them. The truth's attitude is the OXTS's, so a truth whose attitude is off its own
   velocity by an angle turns the truth's direction of travel by it: where the car moves
   along its axis, VO's offset plus the angle is what is left of VO's own error and of the
   written camera-IMU rotation, which is one per recording day.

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


RAW_FRAMES = {"kitti06": ("2011_09_30", "0020", 0, 51), "raw0039": ("2011_09_26", "0039", 0, 160),
              "raw0001": ("2011_09_26", "0001", 0, 54)}
"""The OXTS records of each KITTI drive's frames: date, raw drive, first and end record."""


def oxts_motion_angles_deg(oxts_dir: Path, first: int, end: int) -> tuple[float, float]:
    """Speed-weighted mean angles (deg) of the OXTS's own velocity against its attitude over
    records ``first:end`` where it moves faster than 1 m/s: sideways ``atan2(vl, vf)``
    (positive left) and up ``atan2(vu, vf)`` (positive up)."""
    from odofuse.io.kitti import OXTS_FIELDS, read_oxts

    rec = read_oxts(oxts_dir)[first:end]
    col = {name: k for k, name in enumerate(OXTS_FIELDS)}
    vf, vl, vu = rec[:, col["vf"]], rec[:, col["vl"]], rec[:, col["vu"]]
    m = vf > 1.0
    return (float(np.degrees(np.average(np.arctan2(vl[m], vf[m]), weights=vf[m]))),
            float(np.degrees(np.average(np.arctan2(vu[m], vf[m]), weights=vf[m]))))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_drive_options(ap)
    ap.add_argument("--no-oxts", action="store_true", help="skip the OXTS side angles")
    args = ap.parse_args(argv)
    print("| drive | VO yaw deg | truth yaw deg | VO - truth yaw | VO - truth pitch | "
          "VO scale | OXTS side, up | VO - truth + OXTS: yaw, pitch |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|")
    raw = args.data.resolve() / "raw"
    for drive, arts in vo_runs(args):
        vo = arts["vo"].trajectory.T_world_body
        gt = arts["dataset"].require_ground_truth().T_world_body
        n = min(len(vo), len(gt))
        y_vo, p_vo, d_vo = travel_direction_deg(vo[:n])
        y_gt, p_gt, d_gt = travel_direction_deg(gt[:n])
        oxts = "- | -"
        if drive.name in RAW_FRAMES:
            date, number, first, end = RAW_FRAMES[drive.name]
            side, up = oxts_motion_angles_deg(
                raw / date / f"{date}_drive_{number}_sync" / "oxts", first, end)
            oxts = (f"{side:+.3f}, {up:+.3f} | {y_vo - y_gt + side:+.3f}, "
                    f"{p_vo - p_gt + up:+.3f}")
        print(f"| {drive.name} | {y_vo:.3f} | {y_gt:.3f} | {y_vo - y_gt:+.3f} | "
              f"{p_vo - p_gt:+.3f} | {d_vo / d_gt:.4f} | {oxts} |")
    if args.no_oxts:
        return 0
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
