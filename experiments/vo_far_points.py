"""What VO's far points do to its rotation, direction of travel and scale, rule by rule.

For each drive (``benchmarks/bench_vo.py``'s names: ``synthetic``, ``synthetic_highway``,
``06``, ``0039``, ``0001``, each ``@STEP``; and ``synthetic_long``, ``synthetic_long_full``:
``dataset=synthetic_long`` at its half size or at KITTI's full size) it runs the default VO
(``vo=klt_f2f``) with each ``vo.points.far`` rule and prints VO's summed per-frame rotation
error about cam0's x (pitch), y (yaw) and z (roll) axes in degrees, its distance-weighted
direction of travel against the truth's (yaw, pitch, deg, as ``vo_direction_bias.py``
measures it), its distance scale, the one-frame
RPE, RMSE without alignment and KITTI t_err (decision 0024).

    python experiments/vo_far_points.py --drives 0039 0001 06
    python experiments/vo_far_points.py --drives synthetic_long synthetic_long_full
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))

sys.path.insert(0, str(REPO / "experiments"))

import bench_vo  # noqa: E402
from vo_direction_bias import travel_direction_deg  # noqa: E402


def _load(name: str, data: Path, cache: Path):  # noqa: ANN202 - a Sequence
    if not name.startswith("synthetic_long"):
        return bench_vo.load_drive(name, data, cache)
    from odofuse.data.loaders import load_synthetic
    from odofuse.pipeline.presets import synthetic_preset
    from odofuse.sim.params import CameraRig

    params = synthetic_preset("synthetic_long")
    if name == "synthetic_long_full":
        params = dataclasses.replace(params, camera=CameraRig(
            frame_jitter_std_s=params.camera.frame_jitter_std_s))
    return load_synthetic(cache, params, seed=0, n_jobs=2)


def main() -> None:
    import cv2

    from odofuse.core.geometry import inv_T, so3_log
    from odofuse.vision.vo import run_vo

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--drives", nargs="*", default=["06", "0039", "0001"])
    ap.add_argument("--rules", nargs="*", default=["drop", "bearing"])
    ap.add_argument("--data", type=Path, default=REPO.parent / "shared" / "data" / "kitti")
    ap.add_argument("--cache", type=Path, default=REPO / "outputs" / "cache")
    args = ap.parse_args()
    cv2.setNumThreads(1)
    print("| drive | rule | summed rotation error x / y / z deg | direction yaw / pitch deg "
          "| scale | RPE mdeg | RMSE m | t_err % |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for name in args.drives:
        seq = _load(name, args.data, args.cache)
        T_gt = seq.require_ground_truth().T_world_body
        T_rel_gt = np.einsum("nij,njk->nik", inv_T(T_gt[:-1]), T_gt[1:])
        for rule in args.rules:
            vo, depth = bench_vo.vision_preset("klt_f2f", None, (f"vo.points.far={rule}",))
            res = run_vo(seq.require_frames(), seq.require_calib(), vo, depth)
            yaw_vo, pitch_vo, path_vo = travel_direction_deg(res.T_first_cam0())
            yaw_gt, pitch_gt, path_gt = travel_direction_deg(T_gt)
            d_yaw, d_pitch, scale = yaw_vo - yaw_gt, pitch_vo - pitch_gt, path_vo / path_gt
            R_gt, R_vo = T_rel_gt[:, :3, :3], res.T_prev_curr[:, :3, :3]
            rot = so3_log(np.einsum("nji,njk->nik", R_gt, R_vo))
            rx, ry, rz = np.degrees(rot.sum(axis=0))
            acc = bench_vo.accuracy(res.T_first_cam0(), seq)
            print(f"| {name} | {rule} | {rx:+.3f} / {ry:+.3f} / {rz:+.3f} | {d_yaw:+.3f} / "
                  f"{d_pitch:+.3f} | {scale:.4f} | {acc['rpe_mdeg']:.1f} | {acc['rmse']:.3f} | "
                  f"{acc['t_err']:.3f} |", flush=True)


if __name__ == "__main__":
    main()
