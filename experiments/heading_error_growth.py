"""How each model's heading error grows with the time between two frames, against the truth.

For a run folder (``python -m odofuse ... hydra.run.dir=DIR``) it reads the TUM tracks of the
models and of the ground truth, and for lags of k frames prints the RMS and the mean of the
change over k frames of the yaw error (about cam0's y axis, or the IMU's z axis without
cameras; mrad). A white per-frame error grows as sqrt(k), a rate bias as k (its mean grows
with it), and an error of the truth itself that does not add up (the OXTS attitude's own
noise, a rate sampled at 10 Hz) stops growing. A per-frame sigma measured against the truth
(``sigma=ground_truth``) sees none of this: it takes the k=1 figure.

    python experiments/heading_error_growth.py DIR [DIR ...] [--models imu vision vision_imu]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np


def read_tum(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and (N, 4) quaternions ``qx qy qz qw`` of a TUM file."""
    a = np.loadtxt(path, comments="#", ndmin=2)
    return a[:, 0], a[:, 4:8]


def yaw_error_mrad(run: Path, model: str, axis: int) -> np.ndarray:
    """The model's accumulated rotation error about ``axis`` on the frames it shares with
    the truth (mrad)."""
    from scipy.spatial.transform import Rotation

    t_gt, q_gt = read_tum(run / "trajectories" / "ground_truth.tum.txt")
    t_m, q_m = read_tum(run / "trajectories" / f"{model}.tum.txt")
    common, i_gt, i_m = np.intersect1d(np.round(t_gt, 6), np.round(t_m, 6),
                                       return_indices=True)
    err = Rotation.from_quat(q_gt[i_gt]).inv() * Rotation.from_quat(q_m[i_m])
    return 1e3 * err.as_rotvec()[:, axis]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--models", nargs="*", default=["imu", "vision", "vision_imu"])
    ap.add_argument("--lags", nargs="*", type=int, default=[1, 2, 5, 10, 20, 40])
    args = ap.parse_args()
    for run in args.runs:
        cameras = (run / "trajectories" / "vision.tum.txt").is_file()
        axis = 1 if cameras else 2
        print(f"\n{run}: yaw error change over k frames, RMS / mean mrad "
              f"(about {'cam0 y' if cameras else 'IMU z'})")
        print("| model | " + " | ".join(f"k={k}" for k in args.lags) + " |")
        print("|---|" + "---:|" * len(args.lags))
        for model in args.models:
            if not (run / "trajectories" / f"{model}.tum.txt").is_file():
                continue
            e = yaw_error_mrad(run, model, axis)
            cells = []
            for k in args.lags:
                if k >= len(e):
                    cells.append("-")
                    continue
                dk = e[k:] - e[:-k]
                cells.append(f"{np.sqrt(np.mean(dk**2)):.3f} / {np.mean(dk):+.3f}")
            print(f"| {model} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
