"""Per-track error of KLT and SIFT against the synthetic renderer's truth (docs/vo_klt.md).

Usage: ``python experiments/diag_klt_tracks.py [--seed 1] [--synthetic-cache DIR]
[--win-px 11]``.

On frames 40, 50, ..., 280 of the default synthetic drive rendered from ``--seed``, it
detects corners in frame ``k-1`` (the KLT preset's Shi-Tomasi settings), tracks them one
step into frame ``k`` by pyramidal LK, matches SIFT keypoints of the two frames (ratio
test, mutual check), and compares each position in ``k`` with the true one: the point
back-projected with the renderer's depth at ``k-1`` and moved by the true motion. It
prints the median error (px) for KLT and SIFT, the share of points on a depth
discontinuity (the depth range of the 9x9 neighbourhood exceeds 5 % of the depth) and the
KLT errors by quintile of LK's own residual (``err``). Points beyond 30 m or more than 3 px
off (gross mismatches) are left out.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from odofuse.core.geometry import inv_T, transform_points
from odofuse.data.loaders import load_synthetic
from odofuse.sim import SyntheticParams, render_stereo, synthetic_scene
from odofuse.vision._features import match


def _truth(uv0: np.ndarray, depth_m: np.ndarray, T_k_km1: np.ndarray, K: np.ndarray,
           zmin: np.ndarray, zmax: np.ndarray) -> tuple[np.ndarray, ...]:
    iu = np.clip(np.rint(uv0[:, 0]).astype(int), 0, depth_m.shape[1] - 1)
    iv = np.clip(np.rint(uv0[:, 1]).astype(int), 0, depth_m.shape[0] - 1)
    z = depth_m[iv, iu]
    p = np.column_stack([(uv0[:, 0] - K[0, 2]) * z / K[0, 0],
                         (uv0[:, 1] - K[1, 2]) * z / K[1, 1], z])
    q = transform_points(T_k_km1, p)
    uv = q[:, :2] / q[:, 2:3] * K[0, 0] + K[:2, 2]
    return uv, z, (zmax[iv, iu] - zmin[iv, iu]) / np.maximum(z, 1e-3)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    repo = Path(__file__).resolve().parents[1]
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--synthetic-cache", type=Path, default=repo / "outputs" / "cache")
    ap.add_argument("--win-px", type=int, default=11)
    args = ap.parse_args()
    cv2.setNumThreads(1)
    params = SyntheticParams()
    seq = load_synthetic(args.synthetic_cache, params, seed=args.seed)
    frames, K = seq.require_frames(), seq.require_calib().K
    G = seq.require_ground_truth().T_world_body
    scene = synthetic_scene(params, np.random.default_rng(args.seed))
    sift = cv2.SIFT_create(3000)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 30, 0.01)
    rows: dict[str, list[np.ndarray]] = {"klt": [], "sift": []}
    for k in range(40, min(290, len(frames)), 10):
        left0, left1 = frames.pair(k - 1)[0], frames.pair(k)[0]
        depth = render_stereo(scene, k - 1)[2]
        depth = np.where(np.isfinite(depth), depth, 1e4).astype(np.float32)
        zmax, zmin = cv2.dilate(depth, np.ones((9, 9))), cv2.erode(depth, np.ones((9, 9)))
        T = inv_T(G[k]) @ G[k - 1]
        p0 = cv2.goodFeaturesToTrack(left0, 1500, 0.001, 15.0, blockSize=3)
        p0 = p0.reshape(-1, 2).astype(np.float32)
        p1, st, err = cv2.calcOpticalFlowPyrLK(left0, left1, p0.reshape(-1, 1, 2), None,
                                               winSize=(args.win_px, args.win_px),
                                               maxLevel=3, criteria=crit)
        uv_true, z, disc = _truth(p0.astype(float), depth, T, K, zmin, zmax)
        e = p1.reshape(-1, 2) - uv_true
        ok = st.ravel().astype(bool) & (z < 30) & np.all(np.abs(e) < 3, axis=1)
        rows["klt"].append(np.column_stack([np.hypot(*e[ok].T), disc[ok], err.ravel()[ok]]))
        k0, d0 = sift.detectAndCompute(left0, None)
        k1, d1 = sift.detectAndCompute(left1, None)
        ab = match(d0, d1, False, 0.8, True)
        uv0 = np.array([k0[i].pt for i in ab[:, 0]])
        uv1 = np.array([k1[i].pt for i in ab[:, 1]])
        uv_true, z, disc = _truth(uv0, depth, T, K, zmin, zmax)
        e = uv1 - uv_true
        ok = (z < 30) & np.all(np.abs(e) < 3, axis=1)
        rows["sift"].append(np.column_stack([np.hypot(*e[ok].T), disc[ok],
                                             np.zeros(ok.sum())]))
    print(f"synthetic seed {args.seed}, LK window {args.win_px} px")
    print(f"{'':6}{'points':>8}{'median px':>11}{'on discontinuity':>18}"
          f"{'median px there':>17}{'elsewhere':>11}")
    for name, parts in rows.items():
        a = np.concatenate(parts)
        on = a[:, 1] > 0.05
        print(f"{name:6}{len(a):>8d}{np.median(a[:, 0]):>11.3f}{100 * on.mean():>17.1f}%"
              f"{np.median(a[on, 0]):>17.3f}{np.median(a[~on, 0]):>11.3f}")
    a = np.concatenate(rows["klt"])
    edges = np.quantile(a[:, 2], [0, 0.2, 0.4, 0.6, 0.8, 1.0])
    print("\nKLT by quintile of the LK residual: residual, share on a discontinuity, median px")
    for q in range(5):
        sel = (a[:, 2] >= edges[q]) & (a[:, 2] <= edges[q + 1])
        print(f"  {q + 1}: {np.median(a[sel, 2]):6.2f} {100 * np.mean(a[sel, 1] > 0.05):6.1f}%"
              f" {np.median(a[sel, 0]):7.3f}")


if __name__ == "__main__":
    main()
