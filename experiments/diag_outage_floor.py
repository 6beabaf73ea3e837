"""How far the 10 Hz KITTI OXTS accelerations alone carry a car through a GPS outage.

What error can a causal IMU+GPS filter reach inside the 40-60 s outage of drive
2011_09_30_drive_0020? This diagnostic gives the inertial floor: it starts
each 20 s window from the OXTS's own position and velocity, rotates the synced
accelerations with the OXTS's own attitude (so no attitude error of a filter enters), and
integrates them (trapezoid, and end sample) with the filter's gravity. The error is the
drift of the sampled accelerations alone. It then fits one constant accelerometer bias
(IMU frame) per window, with the truth: a bias that changed sign between windows could
not be learned from the GPS before an outage.

    python experiments/diag_outage_floor.py [--root ../shared/data/kitti/raw]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

WINDOWS_S = ((0, 20), (20, 40), (40, 60), (60, 80), (80, 100))


def load(root: Path, date: str, drive: str) -> dict[str, np.ndarray]:
    """Times (s), OXTS attitude (N, 3, 3), position and velocity (level frame, m, m/s),
    specific force (IMU frame, m/s^2), and the real-record mask of one raw drive."""
    from odofuse.core.geodesy import oxts_to_T_level_imu
    from odofuse.io.kitti import OXTS_FIELDS, read_oxts, read_raw_timestamps

    d = root / date / f"{date}_drive_{drive}_sync" / "oxts"
    rec = read_oxts(d)
    col = {f: rec[:, OXTS_FIELDS.index(f)] for f in OXTS_FIELDS}
    T = oxts_to_T_level_imu(np.stack([col["lat"], col["lon"], col["alt"]], 1),
                            np.stack([col["roll"], col["pitch"], col["yaw"]], 1))
    return {"t_s": read_raw_timestamps(d / "timestamps.txt"), "R": T[:, :3, :3],
            "p": T[:, :3, 3], "v": np.stack([col["ve"], col["vn"], col["vu"]], 1),
            "f": np.stack([col["ax"], col["ay"], col["az"]], 1),
            "real": col["posmode"] >= 0}


def dead_reckon(x: dict[str, np.ndarray], k0: int, k1: int, end_weight: float,
                gravity_mps2: float) -> tuple[np.ndarray, np.ndarray]:
    """(k1-k0, 3) position errors (m) of the integration from record k0 to k1, and the
    (k1-k0, 3, 3) sensitivity of those positions to a constant IMU-frame accel bias."""
    g = np.array([0.0, 0.0, -gravity_mps2])
    t, R, f = x["t_s"], x["R"], x["f"]
    p, v = x["p"][k0].copy(), x["v"][k0].copy()
    Mp, Mv = np.zeros((3, 3)), np.zeros((3, 3))
    err, sens = [], []
    for k in range(k0, k1):
        dt = t[k + 1] - t[k]
        a = (1.0 - end_weight) * (R[k] @ f[k] + g) + end_weight * (R[k + 1] @ f[k + 1] + g)
        Rm = (1.0 - end_weight) * R[k] + end_weight * R[k + 1]
        p = p + v * dt + 0.5 * a * dt * dt
        v = v + a * dt
        Mp = Mp + Mv * dt + 0.5 * Rm * dt * dt
        Mv = Mv + Rm * dt
        err.append(p - x["p"][k + 1])
        sens.append(Mp.copy())
    return np.array(err), np.array(sens)


def rms_3d(e: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum(e**2, axis=1))))


def main(argv: list[str] | None = None) -> int:
    from odofuse.fusion import JointParams

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--root", type=Path, default=REPO.parent / "shared/data/kitti/raw")
    ap.add_argument("--date", default="2011_09_30")
    ap.add_argument("--drive", default="0020")
    args = ap.parse_args(argv)
    x = load(args.root, args.date, args.drive)
    g = JointParams().imu.gravity_mps2
    t = x["t_s"] - x["t_s"][0]
    first_real = int(np.argmax(x["real"]))
    print(f"drive {args.date}_{args.drive}: dead reckoning from the true state at each window's "
          f"start, true attitude, gravity {g} m/s^2")
    print("| window s | speed m/s | trapezoid 3-D RMS m | end sample 3-D RMS m | end error m "
          "| horizontal / vertical RMS m | fitted IMU-frame bias m/s^2 | residual RMS m |")
    print("|---|---:|---:|---:|---:|---|---|---:|")
    for lo, hi in WINDOWS_S:
        k0 = max(int(np.argmin(np.abs(t - lo))), first_real)
        k1 = int(np.argmin(np.abs(t - hi)))
        if k1 <= k0 + 1:
            continue
        e, M = dead_reckon(x, k0, k1, 0.5, g)
        e_end, _ = dead_reckon(x, k0, k1, 1.0, g)
        b = -np.linalg.lstsq(M.reshape(-1, 3), e.reshape(-1), rcond=None)[0]
        r = e + M @ b
        speed = float(np.linalg.norm(x["v"][k0:k1], axis=1).mean())
        hz = float(np.sqrt(np.mean(np.sum(e[:, :2] ** 2, axis=1))))
        vt = float(np.sqrt(np.mean(e[:, 2] ** 2)))
        print(f"| {t[k0]:.0f}-{t[k1]:.0f} | {speed:.1f} | {rms_3d(e):.3f} | {rms_3d(e_end):.3f} | "
              f"{np.linalg.norm(e[-1]):.3f} | {hz:.3f} / {vt:.3f} | "
              f"({b[0]:+.4f}, {b[1]:+.4f}, {b[2]:+.4f}) | {rms_3d(r):.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
