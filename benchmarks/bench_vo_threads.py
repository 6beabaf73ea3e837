"""SIFT+SGBM VO (``vo=sift``) on 1 and 2 cores: seconds per frame, the
speed-up, and equal results.

Usage: ``python benchmarks/bench_vo_threads.py [--data ../shared/data/kitti]
[--drives synthetic 06 0039] [--presets sift thesis] [--synthetic-cache DIR]``.

A single run (not a sweep) gives its job every core (``runtime.threads`` = the cores), and
the ``vo`` step hands them to ``run_vo(..., n_threads=...)``: a thread pool computes the
per-frame features (image reading, SIFT, SGBM) and the pairs' poses ahead of the loop that
chains them. Three ways of running the same VO are timed in this one process, on each drive:

- ``1 core``: ``cv2.setNumThreads(1)``, ``n_threads=1`` (a job of a 2-job sweep);
- ``OpenCV 2``: ``cv2.setNumThreads(2)``, ``n_threads=1`` (a single run before threads);
- ``frames 2``: ``n_threads=2`` (what a single run uses; OpenCV's own threads are 1 meanwhile).

It prints wall seconds per frame (image reading included), the speed-ups over ``1 core``
and over ``OpenCV 2``, and whether the relative poses equal the 1-core ones bit for bit.
Drives: as ``bench_vo.py`` (the synthetic default drive, generated once into
``--synthetic-cache``; KITTI 06 frames 0-50; raw drive 0039, 160 frames).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import cv2
import numpy as np
from bench_vo import load_drive

from odofuse.pipeline.presets import vision_preset
from odofuse.vision.vo import run_vo

PRESETS = ("sift", "thesis")  # conf/vo options, each with the stereo it brings (sgbm)
MODES = (("1 core", 1, 1), ("OpenCV 2", 2, 1), ("frames 2", 1, 2))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    repo = Path(__file__).resolve().parents[1]
    ap.add_argument("--data", type=Path, default=repo.parent / "shared" / "data" / "kitti")
    ap.add_argument("--drives", nargs="*", default=["synthetic", "06", "0039"])
    ap.add_argument("--presets", nargs="*", default=["sift"], choices=PRESETS)
    ap.add_argument("--synthetic-cache", type=Path, default=repo / "outputs" / "cache")
    args = ap.parse_args()
    print("| drive | preset | frames | 1 core s/frame | OpenCV 2 s/frame | frames 2 s/frame "
          "| frames 2 vs 1 core | frames 2 vs OpenCV 2 | same poses |")
    print("|---|---|---:|---:|---:|---:|---:|---:|---|")
    for drive in args.drives:
        seq = load_drive(drive, args.data, args.synthetic_cache)
        frames, calib = seq.require_frames(), seq.require_calib()
        for preset in args.presets:
            vo, depth = vision_preset(preset)
            sec, poses = {}, {}
            for name, cv_threads, n_threads in MODES:
                cv2.setNumThreads(cv_threads)
                t0 = time.perf_counter()
                res = run_vo(frames, calib, vo, depth, n_threads=n_threads)
                sec[name] = (time.perf_counter() - t0) / len(frames)
                poses[name] = res.T_prev_curr
            same = all(np.array_equal(poses["1 core"], p) for p in poses.values())
            print(f"| {drive} | {preset} | {len(frames)} | {sec['1 core']:.3f} | "
                  f"{sec['OpenCV 2']:.3f} | {sec['frames 2']:.3f} | "
                  f"{sec['1 core'] / sec['frames 2']:.2f}x | "
                  f"{sec['OpenCV 2'] / sec['frames 2']:.2f}x | {'yes' if same else 'NO'} |",
                  flush=True)


if __name__ == "__main__":
    main()
