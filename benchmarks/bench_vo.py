"""VO speed and accuracy on the KITTI 06 excerpt (frames 0-50), single-threaded.

Usage: ``python benchmarks/bench_vo.py [--data ../shared/data/kitti] [--last 50]``.
Prints seconds per frame (image reading included), translational RMSE against
``poses/06.txt`` (no alignment, both start at the first pose) and end-point drift
(|p_est[-1] - p_gt[-1]| / ground-truth path length) for the default preset (SIFT + SGBM)
and the fast preset (ORB + sparse row matching).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import cv2
import numpy as np

from odofuse.data.loaders import load_kitti_odometry
from odofuse.vision.depth import DepthParams
from odofuse.vision.vo import VoParams, run_vo

PRESETS = {
    "default (SIFT+SGBM)": (VoParams(), DepthParams()),
    "fast (ORB+sparse)": (VoParams.fast(), DepthParams.fast()),
    "thesis recipe": (VoParams.thesis(), DepthParams()),
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    repo = Path(__file__).resolve().parents[1]
    ap.add_argument("--data", type=Path, default=repo.parent / "shared" / "data" / "kitti")
    ap.add_argument("--last", type=int, default=50)
    ap.add_argument("--presets", nargs="*", default=list(PRESETS))
    args = ap.parse_args()
    cv2.setNumThreads(1)
    seq = load_kitti_odometry(args.data / "odometry", "06", 0, args.last)
    frames, calib = seq.require_frames(), seq.require_calib()
    p_gt = seq.require_ground_truth().p_world_m
    path_m = float(np.linalg.norm(np.diff(p_gt, axis=0), axis=1).sum())
    print(f"KITTI 06 frames 0-{args.last}: {len(frames)} frames, GT path {path_m:.1f} m, "
          f"cv2.setNumThreads(1)")
    print(f"{'preset':<22}{'s/frame':>9}{'RMSE(m)':>9}{'drift(%)':>10}{'failed':>8}"
          f"{'inliers':>9}")
    for name in args.presets:
        vo, depth = PRESETS[name]
        t0 = time.perf_counter()
        res = run_vo(frames, calib, vo, depth)
        s_per_frame = (time.perf_counter() - t0) / len(frames)
        err = np.linalg.norm(res.T_first_cam0()[:, :3, 3] - p_gt, axis=1)
        rmse = float(np.sqrt(np.mean(err**2)))
        print(f"{name:<22}{s_per_frame:>9.3f}{rmse:>9.3f}{100 * err[-1] / path_m:>10.3f}"
              f"{res.n_failed:>8d}{res.n_inliers.mean():>9.0f}")


if __name__ == "__main__":
    main()
