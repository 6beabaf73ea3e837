"""VO speed and accuracy on the KITTI 06 excerpt (frames 0-50), single-threaded.

Usage: ``taskset -c 1 python benchmarks/bench_vo.py [--data ../shared/data/kitti] [--last 50]
[--repeat 3] [--stages]``.
Prints seconds per frame (image reading included; wall clock and process CPU time, the best
of ``--repeat`` runs: on a shared machine the CPU time is the better estimate of the time on
an idle core), translational RMSE against ``poses/06.txt`` (no alignment, both start at the
first pose) and end-point drift (|p_est[-1] - p_gt[-1]| / ground-truth path length) for the
default preset (SIFT + SGBM), the fast preset (ORB + sparse row matching, guided temporal
matching) and the thesis recipe. ``--stages`` adds a per-stage CPU breakdown of the fast
preset (image reading, ORB left/right, stereo row matching, temporal matching, PnP).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from odofuse.core.types import StereoCalib
from odofuse.data.loaders import load_kitti_odometry
from odofuse.data.sequence import StereoFrames
from odofuse.vision import vo as vo_mod
from odofuse.vision._features import detect, make_detector
from odofuse.vision._stereo_ba import triangulate_rectified
from odofuse.vision.depth import DepthParams, keypoint_disparity_px
from odofuse.vision.vo import VoParams, run_vo

PRESETS = {
    "default (SIFT+SGBM)": (VoParams(), DepthParams()),
    "fast (ORB+sparse)": (VoParams.fast(), DepthParams.fast()),
    "thesis recipe": (VoParams.thesis(), DepthParams()),
}


def stage_times_s(frames: StereoFrames, calib: StereoCalib, vo: VoParams,
                  depth: DepthParams) -> dict[str, float]:
    """CPU seconds per frame of each stage of the VO loop (same work as ``run_vo``)."""
    clock = time.process_time
    acc: dict[str, float] = {}

    def timed(name: str, fn: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
        t0 = clock()
        out = fn(*args, **kwargs)
        acc[name] = acc.get(name, 0.0) + clock() - t0
        return out

    pnp, match_pair = vo_mod.estimate_pose_pnp, vo_mod._match_pair
    vo_mod.estimate_pose_pnp = lambda *a, **k: timed("PnP RANSAC + LM", pnp, *a, **k)
    vo_mod._match_pair = lambda *a, **k: timed("temporal matching", match_pair, *a, **k)
    try:
        det = make_detector(vo.detector, vo.n_features)
        prev, guess = None, None
        for i in range(len(frames)):
            left, right = timed("image read", frames.pair, i)
            fl = timed("detect left", detect, left, det, vo.detector)
            fr = timed("detect right", detect, right, det, vo.detector)
            disp = timed("stereo row matching", keypoint_disparity_px, left, right, fl.uv_px,
                         depth, fl.desc, fr.uv_px, fr.desc)
            curr = vo_mod.FrameFeatures(fl, disp, triangulate_rectified(
                fl.uv_px, disp, calib.K, calib.baseline_m))
            if prev is not None:
                t0 = clock()
                guess = vo_mod.estimate_pair(prev, curr, calib, vo, guess).T_prev_curr
                acc["pair (match+PnP)"] = acc.get("pair (match+PnP)", 0.0) + clock() - t0
            prev = curr
    finally:
        vo_mod.estimate_pose_pnp, vo_mod._match_pair = pnp, match_pair
    return {k: v / len(frames) for k, v in acc.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    repo = Path(__file__).resolve().parents[1]
    ap.add_argument("--data", type=Path, default=repo.parent / "shared" / "data" / "kitti")
    ap.add_argument("--last", type=int, default=50)
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--presets", nargs="*", default=list(PRESETS))
    ap.add_argument("--stages", action="store_true")
    args = ap.parse_args()
    cv2.setNumThreads(1)
    seq = load_kitti_odometry(args.data / "odometry", "06", 0, args.last)
    frames, calib = seq.require_frames(), seq.require_calib()
    p_gt = seq.require_ground_truth().p_world_m
    path_m = float(np.linalg.norm(np.diff(p_gt, axis=0), axis=1).sum())
    print(f"KITTI 06 frames 0-{args.last}: {len(frames)} frames, GT path {path_m:.1f} m, "
          f"cv2.setNumThreads(1), best of {args.repeat}")
    print(f"{'preset':<22}{'wall s/f':>9}{'cpu s/f':>9}{'RMSE(m)':>9}{'drift(%)':>10}"
          f"{'failed':>8}{'inliers':>9}")
    for name in args.presets:
        vo, depth = PRESETS[name]
        walls, cpus = [], []
        for _ in range(args.repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            res = run_vo(frames, calib, vo, depth)
            walls.append((time.perf_counter() - t0) / len(frames))
            cpus.append((time.process_time() - c0) / len(frames))
        err = np.linalg.norm(res.T_first_cam0()[:, :3, 3] - p_gt, axis=1)
        rmse = float(np.sqrt(np.mean(err**2)))
        print(f"{name:<22}{min(walls):>9.3f}{min(cpus):>9.3f}{rmse:>9.3f}"
              f"{100 * err[-1] / path_m:>10.3f}{res.n_failed:>8d}{res.n_inliers.mean():>9.0f}")
    if args.stages:
        vo, depth = PRESETS["fast (ORB+sparse)"]
        print("fast preset, CPU ms per frame by stage:")
        for stage, s in stage_times_s(frames, calib, vo, depth).items():
            print(f"  {stage:<22}{1000 * s:>7.1f}")


if __name__ == "__main__":
    main()
