"""Per-frame error of KITTI's synced OXTS rates and accelerations against the OXTS's own
attitude and velocity, per axis, on every shared raw drive that moves.

For each record interval: the gyro's end sample times the interval (what the joint filter
integrates with VO, decision 0005) against the rotation between the two records' attitudes
(``[wx, wy, wz]``, the IMU frame), and the trapezoid of the accelerations turned into the
level frame, gravity removed, against the change of the OXTS velocity (east, north, up; its
mean over the drive removed). Intervals not 0.1-0.11 s long and repeated records are left
out. It prints each drive's RMS, and the medians as a per-frame error and as a noise density
(``/ sqrt(0.1 s)``), beside the joint filter's figures with VO
(``fusion.joint.vo.gyro_noise_density_radps_per_sqrt_hz``,
``fusion.joint.imu.accel_noise_density_mps2_per_sqrt_hz``).

Usage::

    python experiments/gyro_sample_error.py [--root ../shared/data/kitti/raw] [--min-speed 2]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
GRAVITY_MPS2 = 9.81


def drive_errors(drive_dir: Path) -> tuple[int, float, np.ndarray, np.ndarray] | None:
    """``(intervals, mean speed m/s, gyro RMS (3,) rad, accel RMS (3,) m/s)`` of one drive's
    intervals, or None where it has no OXTS timestamps."""
    from odofuse.core.geometry import rot_from_rpy, so3_log
    from odofuse.io.kitti import read_oxts, read_raw_timestamps

    stamps = drive_dir / "oxts" / "timestamps.txt"
    if not stamps.exists():
        return None
    rec = read_oxts(drive_dir / "oxts")
    t = read_raw_timestamps(stamps)
    n = min(len(rec), len(t))
    rec, t = rec[:n], t[:n]
    R = rot_from_rpy(rec[:, 3], rec[:, 4], rec[:, 5])
    dt = np.diff(t)
    keep = (dt >= 0.095) & (dt <= 0.115) & ~np.all(rec[1:, :6] == rec[:-1, :6], axis=1)
    rel = np.array([so3_log(R[k].T @ R[k + 1]) for k in range(n - 1)])
    gyro = rec[1:, 17:20] * dt[:, None] - rel
    a = np.einsum("nij,nj->ni", R, rec[:, 11:14]) - np.array([0.0, 0.0, GRAVITY_MPS2])
    dv = np.diff(rec[:, [7, 6, 10]], axis=0)  # ve, vn, vu: east, north, up
    accel = 0.5 * (a[1:] + a[:-1]) * dt[:, None] - dv
    accel = accel[keep] - accel[keep].mean(axis=0)
    speed = float(np.linalg.norm(rec[:, 8:10], axis=1).mean())
    return (int(keep.sum()), speed, np.sqrt(np.mean(gyro[keep] ** 2, axis=0)),
            np.sqrt(np.mean(accel**2, axis=0)))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--root", type=Path,
                    default=REPO.parent / "shared" / "data" / "kitti" / "raw")
    ap.add_argument("--min-speed", type=float, default=2.0,
                    help="leave out drives slower than this on average (m/s): at rest the "
                         "OXTS heading wanders, and its attitude is no truth for the gyro")
    args = ap.parse_args(argv)
    from odofuse.fusion.joint import JointParams
    from odofuse.fusion.joint.prior import vo_gyro_noise_density

    print("drive | intervals | speed m/s | gyro mrad (x, y, z) | accel mm/s (E, N, U)")
    gyro, accel = [], []
    for drive_dir in sorted(args.root.glob("*/*_sync")):
        out = drive_errors(drive_dir)
        if out is None or out[1] < args.min_speed:
            continue
        k, speed, g, acc = out
        gyro.append(g)
        accel.append(acc)
        print(f"{drive_dir.name} | {k} | {speed:.1f} | "
              f"{', '.join(f'{1e3 * x:.3f}' for x in g)} | "
              f"{', '.join(f'{1e3 * x:.1f}' for x in acc)}")
    if not gyro:
        print(f"no moving drive with OXTS timestamps under {args.root}")
        return 1
    g_med, a_med = np.median(gyro, axis=0), np.median(accel, axis=0)
    density = vo_gyro_noise_density(JointParams())
    p = JointParams()
    root_dt = np.sqrt(0.1)
    print(f"median over {len(gyro)} drives: gyro {', '.join(f'{1e3 * x:.3f}' for x in g_med)} "
          f"mrad a frame ({', '.join(f'{x / root_dt:.2e}' for x in g_med)} rad/sqrt(s)); "
          f"the filter with VO: {1e3 * density * root_dt:.3f} mrad ({density:.1e}) on every "
          "axis")
    print(f"median over {len(accel)} drives: accel "
          f"{', '.join(f'{x / root_dt:.4f}' for x in a_med)} m/s^2/sqrt(Hz) (E, N, U); the "
          f"filter: {p.imu.accel_noise_density_mps2_per_sqrt_hz}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
