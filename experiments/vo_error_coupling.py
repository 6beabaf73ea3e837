"""How VO's per-frame rotation error couples with its translation error on a run.

Reads a run folder's ``trajectories/vision.tum.txt`` and ``ground_truth.tum.txt`` (cam0
in the first cam0 frame: x right, y down, z forward), forms each frame's relative pose
error ``inv(dT_truth) @ dT_vo`` and prints, per cam0 axis, the mean, std and RMS of the
rotation error (rad) and translation error (m), the correlation of the yaw error (about
y) with the lateral error (along x), and the sums over the drive. A yaw error that a
lateral error of the opposite sign accompanies is the rotation-translation ambiguity of
a forward-moving camera: a filter that corrects VO's yaw with the gyro but treats VO's
translation as independent of it keeps the lateral part of the same error.

    python -m odofuse dataset=kitti_raw dataset.root=R/raw dataset.date=2011_09_26 \
        dataset.drive=0001 sensors=vision hydra.run.dir=RUN
    python experiments/vo_error_coupling.py RUN [--save-moment M.npy]

``--save-moment`` writes the (6, 6) second moment ``E[e e^T]`` of ``e = [dt (m), drot
(rad)]`` in cam0 axes (the mean included, unlike a std).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation


def _poses(tum: np.ndarray) -> np.ndarray:
    """(N, 4, 4) poses of TUM rows ``t x y z qx qy qz qw``."""
    T = np.zeros((len(tum), 4, 4))
    T[:, 3, 3] = 1.0
    T[:, :3, :3] = Rotation.from_quat(tum[:, 4:8]).as_matrix()
    T[:, :3, 3] = tum[:, 1:4]
    return T


def per_frame_errors(run: Path) -> np.ndarray:
    """(M, 6) per-frame errors ``[dt_xyz (m), drot_xyz (rad)]`` of vision, cam0 axes."""
    est = np.loadtxt(run / "trajectories" / "vision.tum.txt", ndmin=2)
    ref = np.loadtxt(run / "trajectories" / "ground_truth.tum.txt", ndmin=2)
    idx = np.array([np.argmin(np.abs(ref[:, 0] - t)) for t in est[:, 0]])
    keep = np.abs(ref[idx, 0] - est[:, 0]) < 1e-3
    Te, Tr = _poses(est[keep]), _poses(ref[idx[keep]])
    dTe = np.linalg.inv(Te[:-1]) @ Te[1:]
    dTr = np.linalg.inv(Tr[:-1]) @ Tr[1:]
    E = np.linalg.inv(dTr) @ dTe
    e = np.c_[dTe[:, :3, 3] - dTr[:, :3, 3], Rotation.from_matrix(E[:, :3, :3]).as_rotvec()]
    return e[np.isfinite(e).all(axis=1)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run", type=Path)
    ap.add_argument("--save-moment", type=Path)
    a = ap.parse_args()
    e = per_frame_errors(a.run)
    names = ["t_x_m", "t_y_m", "t_z_m", "rot_x_rad", "rot_y_rad", "rot_z_rad"]
    print(f"{len(e)} frame pairs")
    print("| error | mean | std | rms | sum |\n|---|---:|---:|---:|---:|")
    for j, n in enumerate(names):
        c = e[:, j]
        print(f"| {n} | {c.mean():.2e} | {c.std():.2e} | {np.sqrt(np.mean(c**2)):.2e} "
              f"| {c.sum():.3f} |")
    print(f"corr(yaw error, lateral error) = {np.corrcoef(e[:, 4], e[:, 0])[0, 1]:.2f}")
    if a.save_moment:
        np.save(a.save_moment, e.T @ e / len(e))


if __name__ == "__main__":
    main()
