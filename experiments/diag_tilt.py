"""How much of a run's position error is one tilt, one heading offset and one scale.

Usage: ``python experiments/diag_tilt.py RUN_DIR [MODEL ...]`` (RUN_DIR: a run's folder with
``trajectories/ground_truth.kitti.txt``; models default to every ``*.kitti.txt`` there).

For each model it fits, by least squares, a rotation about the first pose's x and y axes
(pitch and yaw of a cam0 frame: x right, y down, z forward) and a scale, applied to the
positions relative to the first pose, and prints the RMSE before and after, the fitted
angles and scale, and the end-point error. A trajectory whose error is mostly such a
global term has the right shape but a wrong initial attitude, mounting or scale.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from odofuse.io.kitti import read_poses


def positions(path: Path) -> np.ndarray:
    """(N, 3) positions of a KITTI pose file."""
    return read_poses(path)[:, :3, 3]


def _rms(r: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.sum(r.reshape(-1, 3) ** 2, axis=1))))


def fit(p: np.ndarray, gt: np.ndarray) -> tuple[float, float, np.ndarray]:
    """``(rmse before, rmse after, [pitch_rad, yaw_rad, scale - 1])``."""
    p0, g0 = p - p[0], gt - gt[0]

    def res(x: np.ndarray) -> np.ndarray:
        R = Rotation.from_rotvec([x[0], x[1], 0.0]).as_matrix()
        return ((1.0 + x[2]) * p0 @ R.T - g0).ravel()

    sol = least_squares(res, np.zeros(3))
    return _rms(p - gt), _rms(res(sol.x)), sol.x


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("models", nargs="*")
    args = ap.parse_args()
    traj = args.run / "trajectories"
    gt_path = traj / "ground_truth.kitti.txt"
    if not gt_path.is_file():
        raise SystemExit(f"{gt_path}: no ground truth in this run")
    gt = positions(gt_path)
    models = args.models or sorted(p.name[:-len(".kitti.txt")] for p in
                                   traj.glob("*.kitti.txt") if p.name != gt_path.name)
    print(f"{'model':<22}{'RMSE m':>8}{'fitted':>8}{'pitch deg':>10}{'yaw deg':>9}"
          f"{'scale %':>9}  end error m (x, y, z)")
    for m in models:
        p = positions(traj / f"{m}.kitti.txt")
        if len(p) != len(gt):
            print(f"{m:<22} {len(p)} poses, ground truth {len(gt)}: skipped")
            continue
        before, after, x = fit(p, gt)
        print(f"{m:<22}{before:>8.3f}{after:>8.3f}{np.degrees(x[0]):>10.3f}"
              f"{np.degrees(x[1]):>9.3f}{100 * x[2]:>9.2f}  {np.round(p[-1] - gt[-1], 3)}")


if __name__ == "__main__":
    main()
