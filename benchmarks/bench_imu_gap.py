"""Error of bridging an IMU gap in one step, on the KITTI raw OXTS drives.

The figures behind ``odofuse.online.MAX_IMU_GAP_S``
(``docs/decisions/0013-online-imu-gap-limit.md``). For every OXTS-only drive under
``--root``, from every 5th record where the true speed is at least ``--min-speed`` m/s, the
true state (OXTS position, velocity by central differences, attitude; zero biases, zero
covariance) is propagated over the next ``m`` records (``g`` ~ 0.1 m s) three ways: one
trapezoid IMU step from sample k to sample k+m (what the joint filter does with two samples
``g`` apart), the constant-velocity model (``EskfState.propagate_cv``, what bridges a gap),
and the 10 Hz trapezoid over every sample (what the samples would have given). Printed: the
horizontal error against the truth at k+m (median, 95th percentile, max) and the 2-D
position std that each step's process noise claims (``JointParams()`` defaults).

    python benchmarks/bench_imu_gap.py [--root ../shared/data/kitti/raw] [--min-speed 2]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from odofuse.data.loaders import load_kitti_raw
from odofuse.fusion.eskf import EskfState
from odofuse.fusion.joint import JointParams, eskf_params

GAPS = (1, 2, 3, 4, 5, 7, 10, 20)  # records (0.1 s each)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--root", type=Path, default=Path("../shared/data/kitti/raw"))
    ap.add_argument("--min-speed", type=float, default=2.0)
    args = ap.parse_args()
    prm = eskf_params(JointParams(), use_vo=False)
    models = ("imu_one_step", "const_vel", "imu_10hz")
    err = {m: {k: [] for k in models} for m in GAPS}
    claimed = {m: {} for m in GAPS}
    drives = sorted(args.root.glob("*/*_drive_*_sync"))
    for d in drives:
        date, drive = d.parent.name, d.name.split("_drive_")[1][:4]
        seq = load_kitti_raw(args.root, date, drive)
        if seq.frames is not None:  # truth of image drives is in cam0: OXTS-only drives
            continue
        t, T = seq.t_s, seq.ground_truth.T_world_body
        p, f, w = T[:, :3, 3], seq.imu.accel_mps2, seq.imu.gyro_radps
        v = np.gradient(p, t, axis=0)
        for k in range(1, len(t) - 1, 5):
            if np.linalg.norm(v[k]) < args.min_speed:
                continue
            for m in GAPS:
                j = k + m
                if j >= len(t):
                    break
                for model in models:
                    s = EskfState(p[k], v[k], T[k, :3, :3], np.zeros(17), prm, False)
                    if model == "imu_one_step":
                        s.propagate_imu(f[k], f[j], w[k], w[j], t[j] - t[k])
                    elif model == "const_vel":
                        s.propagate_cv(t[j] - t[k])
                    else:
                        for i in range(k, j):
                            s.propagate_imu(f[i], f[i + 1], w[i], w[i + 1], t[i + 1] - t[i])
                    err[m][model].append(np.linalg.norm(s.p[:2] - p[j, :2]))
                    if model != "imu_10hz":
                        claimed[m][model] = np.sqrt(np.trace(s.P[:2, :2]))
    n = len(err[GAPS[0]][models[0]])
    print(f"{len(drives)} drives, {n} starts at >= {args.min_speed} m/s")
    print("gap_s  model          median_m  p95_m   max_m   claimed_2d_std_m")
    for m in GAPS:
        for model in models:
            e = np.asarray(err[m][model])
            c = claimed[m].get(model)
            print(f"{0.1 * m:5.1f}  {model:13s} {np.median(e):8.3f} {np.percentile(e, 95):7.3f} "
                  f"{e.max():7.3f}   {'-' if c is None else f'{c:.3f}'}")


if __name__ == "__main__":
    main()
