"""Real-time factor of the online API (``odofuse.online``) on KITTI raw 2011_09_26_drive_0039.

The pipeline (``sensors=vision_imu_gps gps.sigma_m=1.5 seed=0``, defaults otherwise) gives the
initial state, the sigmas and the degraded GPS fixes, and the batch joint filter's causal
track; then the drive is replayed frame by frame through :class:`odofuse.online.OnlineFusion`
(``add_gps``, ``add_imu``, ``add_stereo``: image reading and stereo VO included) and the
script prints the wall time per frame, the real-time factor (drive seconds / wall seconds; >1
is faster than real time), and the largest position difference to the batch causal track.

    python benchmarks/bench_online.py                     # ../shared/data/kitti/raw, 160 frames
    python benchmarks/bench_online.py --frames 40 --extra vo=orb
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--root", type=Path, default=REPO.parent / "shared/data/kitti/raw")
    ap.add_argument("--date", default="2011_09_26")
    ap.add_argument("--drive", default="0039")
    ap.add_argument("--frames", type=int, default=None, help="first N frames only")
    ap.add_argument("--extra", action="append", default=[], help="Hydra override, repeatable")
    args = ap.parse_args(argv)
    import logging

    logging.getLogger("odofuse").setLevel(logging.WARNING)
    from benchmarks.bench_drives import compose
    from odofuse.fusion import align_gps
    from odofuse.online import OnlineFusion
    from odofuse.pipeline.app import execute
    from odofuse.pipeline.fusion_params import fusion_params
    from odofuse.pipeline.steps.fusion import fusion_inputs
    from odofuse.pipeline.steps.sources import vision_settings

    extra = ["sensors=vision_imu_gps", *args.extra]
    if args.frames:
        extra.append(f"dataset.last={args.frames - 1}")
    with tempfile.TemporaryDirectory(prefix="bench_online_") as tmp:
        plain = compose(args.root, args.date, args.drive, Path(tmp) / "cache", Path(tmp), extra)
        arts, _ = execute(plain, ("fusion",))
    ds = arts["dataset"]
    inputs = fusion_inputs(ds, arts["vo"], arts["imu"], arts["gps"], arts["calibration"])
    batch = arts["fusion"]["vision_imu_gps"]
    prm = fusion_params(plain["fusion"])
    vo_p, depth_p = vision_settings(plain)
    online = OnlineFusion(inputs.init, inputs.sigmas, prm.settings,
                          {"vision", "imu", "gps"}, calib=ds.require_calib(), vo=vo_p,
                          depth=depth_p, imu_grade=ds.imu_grade)
    z = align_gps(inputs.t_s, inputs.gps)
    frames = ds.require_frames()
    filled = inputs.imu_filled if inputs.imu_filled is not None else np.zeros(inputs.n, bool)
    T = np.empty((inputs.n, 4, 4))
    t0 = time.perf_counter()
    for k, t in enumerate(inputs.t_s):
        if np.all(np.isfinite(z[k])):
            online.add_gps(t, z[k])
        online.add_imu(t, inputs.imu.accel_mps2[k], inputs.imu.gyro_radps[k], bool(filled[k]))
        left, right = frames.pair(k)
        T[k] = online.add_stereo(t, left, right).T_level_imu
    wall = time.perf_counter() - t0
    # the filter alone: the same epochs fed the batch VO's relative poses
    filt = OnlineFusion(inputs.init, inputs.sigmas, prm.settings, {"vision", "imu", "gps"},
                        calib=ds.require_calib(), imu_grade=ds.imu_grade)
    t1 = time.perf_counter()
    for k, t in enumerate(inputs.t_s):
        if np.all(np.isfinite(z[k])):
            filt.add_gps(t, z[k])
        filt.add_imu(t, inputs.imu.accel_mps2[k], inputs.imu.gyro_radps[k], bool(filled[k]))
        ok = k > 0 and not inputs.vo_failed[k - 1]
        filt.add_vo(t, inputs.vo_T_prev_curr[k - 1] if ok else None)
    wall_filter = time.perf_counter() - t1
    span = float(inputs.t_s[-1] - inputs.t_s[0])
    diff = np.abs(T[:, :3, 3] - batch.info["T_level_imu_filtered"][:, :3, 3]).max()
    print(f"{args.date}_drive_{args.drive}: {inputs.n} stereo frames, {span:.1f} s of drive")
    print(f"online wall time {wall:.2f} s = {1e3 * wall / inputs.n:.0f} ms per frame "
          f"(image reading + stereo VO + filter)")
    print(f"real-time factor {span / wall:.2f} (drive seconds / wall seconds; >1: faster "
          "than real time)")
    print(f"filter alone (batch VO poses fed through add_vo): {1e3 * wall_filter / inputs.n:.2f} "
          f"ms per frame, real-time factor {span / wall_filter:.0f}")
    print(f"largest position difference to the batch causal track: {diff:.2e} m "
          f"(batch smoothed={batch.info.get('smoothed')})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
