"""Does each VO pair's PnP covariance describe its error? Per-pair NEES against the truth.

For each drive of ``benchmarks/bench_fusion_drives.py`` it runs the pipeline up to ``vo``
(shared cache) and compares every pair's relative pose with the truth's in the convention
of :mod:`odofuse.core.pnp_covariance`: ``dt = t_vo - t_truth`` in the previous camera's
axes, ``phi = log(R_truth^T R_vo)``. It prints the mean and median NEES of the 6-vector
``[dt, phi]`` under ``VoResult.cov_prev_curr`` (6 for a consistent covariance), the NEES of
the translation and rotation blocks alone (3 each), the correlation of the lateral error
(cam0 x) with the yaw error (about cam0 y) as measured and as the covariance states it, and
the RMS error against the RMS stated sigma per axis. On KITTI the truth's own per-frame
noise (OXTS) is part of the measured error.

    python experiments/vo_pnp_nees.py --drives synthetic,kitti06,raw0039,raw0001
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))
sys.path.insert(0, str(REPO / "experiments"))

from _vo_runs import add_drive_options, vo_runs  # noqa: E402


def _nees(e: np.ndarray, C: np.ndarray) -> np.ndarray:
    """(M,) ``e_k^T C_k^-1 e_k`` of (M, D) errors and (M, D, D) covariances."""
    return np.einsum("ki,kij,kj->k", e, np.linalg.inv(C), e)


def pair_errors(arts: dict) -> tuple[np.ndarray, np.ndarray]:
    """(M, 6) errors ``[dt, phi]`` of the VO pairs and their (M, 6, 6) stated covariances
    (pairs without a covariance left out)."""
    from odofuse.core.geometry import relative_T, so3_log

    vo, truth = arts["vo"], arts["dataset"].require_ground_truth()
    T_vo = relative_T(vo.trajectory.T_world_body)
    T_gt = relative_T(truth.T_world_body)
    n = min(len(T_vo), len(T_gt))
    cov = vo.result.cov_prev_curr[:n]
    T_vo, T_gt = T_vo[:n], T_gt[:n]
    dt = T_vo[:, :3, 3] - T_gt[:, :3, 3]
    phi = so3_log(np.swapaxes(T_gt[:, :3, :3], -1, -2) @ T_vo[:, :3, :3])
    ok = np.all(np.isfinite(cov.reshape(n, -1)), axis=1)
    return np.hstack([dt, phi])[ok], cov[ok]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    add_drive_options(ap)
    args = ap.parse_args(argv)
    for drive, arts in vo_runs(args):
        e, C = pair_errors(arts)
        full = _nees(e, C)
        trans, rot = _nees(e[:, :3], C[:, :3, :3]), _nees(e[:, 3:], C[:, 3:, 3:])
        corr = np.corrcoef(e[:, 0], e[:, 4])[0, 1]
        stated = np.mean(C[:, 0, 4] / np.sqrt(C[:, 0, 0] * C[:, 4, 4]))
        print(f"{drive.name}: {len(e)} pairs; NEES of [dt, phi] mean {full.mean():.1f} "
              f"(median {np.median(full):.1f}, 6 if consistent); translation "
              f"{trans.mean():.1f}, rotation {rot.mean():.1f} (3 each)")
        print(f"  corr(lateral dt_x, yaw phi_y): measured {corr:.2f}, stated {stated:.2f}")
        rms_stated = np.sqrt(np.mean(C[:, range(6), range(6)], axis=0))
        print(f"  RMS error  {np.sqrt(np.mean(e**2, axis=0)).round(5).tolist()}")
        print(f"  RMS stated {rms_stated.round(5).tolist()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
