"""Does a disparity offset explain VO's direction of travel or its scale?

A stereo rig whose written calibration is off (the principal points of the two cameras, the
rectification) reads every disparity off by about the same fraction of a pixel, which makes
depth wrong by a depth-dependent factor. For each drive (``benchmarks/bench_vo.py``'s
names) this runs the default VO (``vo=klt_f2f``) with each offset added to every disparity
of the stereo step, and prints VO's distance-weighted direction of travel against the
truth's (yaw, pitch, deg, as ``vo_direction_bias.py`` measures it), its distance scale and
its RMSE without alignment.

    python experiments/vo_disparity_offset.py --drives 0039 0001 --offsets-px 0 -0.1 0.1 -0.2 0.2
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))
sys.path.insert(0, str(REPO / "experiments"))

import bench_vo  # noqa: E402
from vo_direction_bias import travel_direction_deg  # noqa: E402


def offset_disparities(offset_px: float) -> Callable[[], None]:
    """Add ``offset_px`` to every disparity the VO's stereo step measures; returns the
    function that undoes it."""
    import odofuse.vision.vo.frame as vo_frame

    original = vo_frame.keypoint_disparity_px

    def shifted(*args: Any, **kwargs: Any) -> np.ndarray:
        return original(*args, **kwargs) + offset_px

    vo_frame.keypoint_disparity_px = shifted

    def undo() -> None:
        vo_frame.keypoint_disparity_px = original

    return undo


def main() -> None:
    import cv2

    from odofuse.vision.vo import run_vo

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--drives", nargs="*", default=["0039", "0001"])
    ap.add_argument("--offsets-px", nargs="*", type=float, default=[0.0, -0.1, 0.1, -0.2, 0.2])
    ap.add_argument("--data", type=Path, default=REPO.parent / "shared" / "data" / "kitti")
    ap.add_argument("--cache", type=Path, default=REPO / "outputs" / "cache")
    args = ap.parse_args()
    cv2.setNumThreads(1)
    print("| drive | disparity offset px | direction yaw / pitch deg | scale | RMSE m |")
    print("|---|---:|---:|---:|---:|")
    vo, depth = bench_vo.vision_preset("klt_f2f", None, ())
    for name in args.drives:
        seq = bench_vo.load_drive(name, args.data, args.cache)
        yaw_gt, pitch_gt, path_gt = travel_direction_deg(seq.require_ground_truth().T_world_body)
        for off in args.offsets_px:
            undo = offset_disparities(off)
            try:
                res = run_vo(seq.require_frames(), seq.require_calib(), vo, depth)
            finally:
                undo()
            yaw, pitch, path = travel_direction_deg(res.T_first_cam0())
            acc = bench_vo.accuracy(res.T_first_cam0(), seq)
            print(f"| {name} | {off:+.2f} | {yaw - yaw_gt:+.3f} / {pitch - pitch_gt:+.3f} | "
                  f"{path / path_gt:.4f} | {acc['rmse']:.3f} |", flush=True)


if __name__ == "__main__":
    main()
