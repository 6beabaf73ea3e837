"""What VO's far points do to its rotation, direction of travel and scale, rule by rule.

For each drive (``benchmarks/bench_vo.py``'s names: ``synthetic``, ``synthetic_highway``,
``06``, ``0039``, ``0001``, each ``@STEP``; and ``synthetic_long``, ``synthetic_long_full``:
``dataset=synthetic_long`` at its half size or at KITTI's full size) it runs the default VO
(``vo=klt_f2f``) with each ``vo.points.far`` rule and prints VO's summed per-frame rotation
error about cam0's x (pitch), y (yaw) and z (roll) axes in degrees, its distance-weighted
direction of travel against the truth's (yaw, pitch, deg), its distance scale, the one-frame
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

import bench_vo  # noqa: E402


def _load(name: str, data: Path, cache: Path):  # noqa: ANN202 - a Sequence
    if not name.startswith("synthetic_long"):
        return bench_vo.load_drive(name, data, cache)
    from omegaconf import OmegaConf

    from odofuse._resources import conf_dir
    from odofuse.data.loaders import load_synthetic
    from odofuse.pipeline.schema import to_params
    from odofuse.sim.params import CameraRig, SyntheticParams

    cfg = OmegaConf.to_container(OmegaConf.load(conf_dir() / "dataset" / "synthetic_long.yaml"))
    assert isinstance(cfg, dict)
    params = to_params(SyntheticParams, cfg["synthetic"])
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
            t_gt, t_vo = T_rel_gt[:, :3, 3], res.T_prev_curr[:, :3, 3]
            moving = np.linalg.norm(t_gt, axis=1) > 0.2
            w = np.linalg.norm(t_gt[moving], axis=1)

            def yaw(t: np.ndarray) -> np.ndarray:
                return np.degrees(np.arctan2(t[:, 0], t[:, 2]))

            def pitch(t: np.ndarray) -> np.ndarray:
                return np.degrees(np.arctan2(-t[:, 1], t[:, 2]))

            d_yaw = np.average(yaw(t_vo[moving]) - yaw(t_gt[moving]), weights=w)
            d_pitch = np.average(pitch(t_vo[moving]) - pitch(t_gt[moving]), weights=w)
            scale = np.linalg.norm(t_vo[moving], axis=1).sum() / w.sum()
            R_gt, R_vo = T_rel_gt[:, :3, :3], res.T_prev_curr[:, :3, :3]
            rot = so3_log(np.einsum("nji,njk->nik", R_gt, R_vo))
            rx, ry, rz = np.degrees(rot.sum(axis=0))
            acc = bench_vo.accuracy(res.T_first_cam0(), seq)
            print(f"| {name} | {rule} | {rx:+.3f} / {ry:+.3f} / {rz:+.3f} | {d_yaw:+.3f} / "
                  f"{d_pitch:+.3f} | {scale:.4f} | {acc['rpe_mdeg']:.1f} | {acc['rmse']:.3f} | "
                  f"{acc['t_err']:.3f} |", flush=True)


if __name__ == "__main__":
    main()
