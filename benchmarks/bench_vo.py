"""VO speed and accuracy of every preset on every drive, fast motion included, single-threaded.

Usage: ``taskset -c 1 python benchmarks/bench_vo.py [--data ../shared/data/kitti]
[--drives synthetic 06 0039@3 ...] [--presets ...] [--repeat 1] [--no-stages]
[--synthetic-cache DIR] [--klt-variant vo.PART.KEY=VALUE,...]
[--variant VO:vo.PART.KEY=VALUE,...] [--hat]``.

Drives (:data:`DRIVES` by default): the synthetic default drive (300 frames, generated once
into ``--synthetic-cache``), ``synthetic_highway`` (``conf/dataset/synthetic_highway.yaml``:
27 m/s, 2.7 m between frames, most texture far), KITTI odometry 06 frames 0-50 and KITTI
raw ``2011_09_26_drive_0039_sync`` (160 frames) and ``_0001_sync`` (54 frames);
``NAME@STEP`` keeps every STEP-th frame of a drive (``0039@3``: 1.4-2.5 m between frames,
as on a highway at 10 Hz); ``synthetic:SEED`` is the default drive rendered from another
seed (another world), ``synthetic:A-B`` the worlds of seeds A to B.
For every preset on every drive it prints seconds per frame (image reading included; wall
clock and process CPU time, the best of ``--repeat`` runs: on a shared machine the CPU time
is the better estimate of the time on an idle core), the position RMSE against ground truth
(no alignment, both start at the first pose), end-point drift (% of the path), the KITTI
devkit's t_err (% over 100-800 m segments, NaN on drives shorter than 100 m), and the ATE
after an SE(3) alignment; then the ratio of each preset's CPU time to the thesis recipe's in
the same run, and a per-stage CPU breakdown of the default and of SIFT+SGBM
(``--stages-preset``) on KITTI 06. The closing verdict, the default against SIFT+SGBM per
drive, takes the RMSE as the pipeline scores it: against the real truth only where the
logger filled in records (KITTI 06's first 12), marked "(real)".

With two or more synthetic worlds it also prints each preset's mean and median over them
(one 300-frame drive's RMSE and drift are dominated by the slowly varying part of the
per-pair errors, so they differ 2x between worlds and between presets of the same per-pair
accuracy). ``--hat`` prints, for each preset on each drive, a ground-truth-free estimate
of its per-pair error (RMS over the pairs, translation mm and rotation millidegrees):
the three-cornered hat ``var_X = (v_XA + v_XB - v_AB) / 2`` from the mean squared
differences ``v`` between its relative poses and those of two reference presets A, B
(SIFT+SGBM and ORB+sparse, which share no detector or stereo with each other or with
KLT+NCC; the estimate assumes the three errors independent). On KITTI the one-frame RPE
against ground truth is dominated by the reference's own noise; this is not.
"""

from __future__ import annotations

import argparse
import functools
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from odofuse._malloc import keep_heap_pad
from odofuse.core.geometry import so3_log
from odofuse.core.kitti_devkit import kitti_segment_errors
from odofuse.core.metrics import anchor_at_first, ate, drift_pct, position_error_m, rpe
from odofuse.core.three_cornered_hat import three_cornered_hat
from odofuse.core.types import StereoCalib, Trajectory
from odofuse.data.loaders import load_kitti_odometry, load_kitti_raw, load_synthetic
from odofuse.data.sequence import Sequence, StereoFrames
from odofuse.pipeline.presets import synthetic_preset, vision_preset
from odofuse.sim.params import SyntheticParams
from odofuse.vision.depth import DepthParams
from odofuse.vision.vo import VoParams, run_vo
from odofuse.vision.vo import frame as vo_frame
from odofuse.vision.vo import pose as vo_pose

PRESETS: dict[str, tuple[str, str | None, tuple[str, ...]]] = {
    # conf/vo option, conf/depth option (None: the one the VO option brings), overrides
    "klt (KLT+NCC)": ("klt", None, ()),
    "klt+lk (KLT+LK)": ("klt", "lk", ()),
    "klt_f2f (frame-to-frame KLT)": ("klt_f2f", None, ()),
    "klt_dense (KLT 2000 + sub-pixel NCC)": ("klt_dense", None, ()),
    "sift (SIFT+SGBM)": ("sift", None, ()),
    "fast (ORB+sparse)": ("orb", None, ()),
    "thesis recipe": ("thesis", None, ()),
}


@functools.cache
def preset(name: str) -> tuple[VoParams, DepthParams]:
    """The settings of preset ``name`` as the config composes them."""
    return vision_preset(*PRESETS[name])
YARDSTICK = "thesis recipe"
DEFAULT = "klt_f2f (frame-to-frame KLT)"
"""The pipeline's default (``vo=klt_f2f depth=ncc_sub`` in ``conf/config.yaml``)."""
SIFT = "sift (SIFT+SGBM)"
"""The thesis-faithful SIFT+SGBM (``vo=sift``): beside the
default in the per-stage breakdown, and a reference of the three-cornered hat."""


DRIVES = ("synthetic", "synthetic_highway", "06", "06@2", "06@3", "0039", "0039@2", "0039@3",
          "0001", "0001@2")
"""The drives run by default: every stereo drive of ``../shared``, each at fast motion too."""


@functools.cache
def highway() -> SyntheticParams:
    """The drive of ``dataset=synthetic_highway`` (``conf/dataset/synthetic_highway.yaml``)."""
    return synthetic_preset("synthetic_highway")


def is_synthetic(name: str) -> bool:
    return name == "synthetic" or name.startswith("synthetic:")


def load_drive(name: str, data: Path, synthetic_cache: Path) -> Sequence:
    """One of the benchmark drives by name: ``synthetic``, ``synthetic:SEED``,
    ``synthetic_highway`` (:func:`highway`), ``06``, ``0039``, ``0001``; ``NAME@STEP`` keeps
    every ``STEP``-th frame (fast motion: ``0039@3`` moves 1.4-2.5 m between frames)."""
    name, at, step_s = name.partition("@")
    if at and not (step_s.isdigit() and int(step_s) >= 1):
        raise SystemExit(f"--drives: {name}@{step_s}: the step is not an integer >= 1")
    step = int(step_s) if at else 1
    if name == "synthetic_highway":
        return load_synthetic(synthetic_cache, highway(), seed=0, step=step)
    if is_synthetic(name):
        seed = int(name.partition(":")[2] or 0)
        return load_synthetic(synthetic_cache, SyntheticParams(), seed=seed, step=step)
    if name == "06":
        # with the raw OXTS: it flags records 0-11, whose truth is made up (real_truth)
        return load_kitti_odometry(data / "odometry", "06", 0, 50, step=step,
                                   raw_root=data / "raw")
    if name in ("0039", "0001"):
        return load_kitti_raw(data / "raw", "2011_09_26", name, step=step)
    raise SystemExit(f"unknown drive {name!r} (synthetic, synthetic:SEED, synthetic_highway, "
                     "06, 0039, 0001, each optionally @STEP)")


def expand_drives(names: list[str]) -> list[str]:
    """``synthetic:A-B`` -> ``synthetic:A, ..., synthetic:B``; other names unchanged."""
    out: list[str] = []
    for name in names:
        head, _, seeds = name.partition(":")
        lo, dash, hi = seeds.partition("-")
        if head == "synthetic" and dash:
            if not (lo.isdigit() and hi.isdigit() and int(lo) <= int(hi)):
                raise SystemExit(f"--drives: {name!r} is not synthetic:A-B with A <= B")
            out += [f"synthetic:{k}" for k in range(int(lo), int(hi) + 1)]
        else:
            out.append(name)
    return out


def world_summary(rows: dict[str, dict[str, dict[str, float]]]) -> list[str]:
    """Lines with each preset's mean and median of RMSE, drift, t_err and the one-frame
    RPE over the synthetic worlds in ``rows`` (``rows[drive][preset]`` -> metrics)."""
    worlds = [d for d in rows if is_synthetic(d)]
    if len(worlds) < 2:
        return []
    presets = [p for p in rows[worlds[0]] if all(p in rows[d] for d in worlds)]
    keys = ("rmse", "drift", "t_err", "rpe_mm", "rpe_mdeg")
    w = max(20, *(len(n) + 1 for n in presets))
    lines = [f"\nover the {len(worlds)} synthetic worlds ({', '.join(worlds)}): mean / median",
             f"{'preset':<{w}}" + "".join(f"{k:>16}" for k in
                                          ("RMSE m", "drift %", "t_err %", "RPE mm", "mdeg"))]
    for p in presets:
        cells = []
        for k in keys:
            v = np.array([rows[d][p][k] for d in worlds])
            cells.append(f"{np.mean(v):>8.3f} / {np.median(v):<6.3f}")
        lines.append(f"{p:<{w}}" + "".join(cells))
    return lines


def default_against_sift(rows: dict[str, dict[str, dict[str, float]]]) -> list[str]:
    """Lines with the default's RMSE and t_err over SIFT+SGBM's on each drive that ran both,
    and on how many drives the default is no worse in both. The RMSE is the one the pipeline
    scores (:func:`real_truth`'s where the logger filled in records, marked "real")."""
    out, wins, n = [], 0, 0
    for drive, by in rows.items():
        if DEFAULT not in by or SIFT not in by:
            continue
        d, s = by[DEFAULT], by[SIFT]
        key = "rmse_real" if "rmse_real" in d and "rmse_real" in s else "rmse"
        ok = d[key] <= s[key] and not d["t_err"] > s["t_err"]  # t_err NaN below 100 m
        wins, n = wins + ok, n + 1
        t_ratio = d["t_err"] / s["t_err"]
        t_txt = "     -" if np.isnan(t_ratio) else f"{t_ratio:6.2f}x"
        real = " (real)" if key == "rmse_real" else "       "
        out.append(f"  {drive:<18} RMSE {d[key] / s[key]:6.2f}x{real}  t_err {t_txt}  "
                   f"{'no worse' if ok else 'WORSE'}")
    if not n:
        return []
    return [f"\ndefault ({DEFAULT}) over {SIFT}, no worse in RMSE and t_err on {wins} of {n} "
            "drives:", *out]


def hat_lines(traj: dict[str, Trajectory], ref_a: str, ref_b: str) -> list[str]:
    """Three-cornered-hat per-pair errors of every preset in ``traj`` (its VO trajectory),
    against the references ``ref_a`` and ``ref_b`` (see the module docstring); a preset that
    is a reference is estimated from the other one and the first further preset."""
    if ref_a not in traj or ref_b not in traj or len(traj) < 3:
        return [f"  (--hat needs {ref_a!r}, {ref_b!r} and one more preset)"]
    v = {}
    for a in traj:
        for b in traj:
            if a < b:
                r = rpe(traj[a], traj[b])  # one-frame pairs: the relative poses' differences
                v[(a, b)] = v[(b, a)] = np.array([np.mean(r["trans_m"] ** 2),
                                                  np.mean(r["rot_rad"] ** 2)])
    others = [p for p in traj if p not in (ref_a, ref_b)]
    lines = []
    for x in traj:
        a, b = (ref_a, ref_b) if x in others else \
            ((ref_b if x == ref_a else ref_a), others[0])
        t, r = (np.sqrt(three_cornered_hat(v[(x, a)][k], v[(x, b)][k], v[(a, b)][k]))
                for k in (0, 1))
        lines.append(f"  {x:<40} {1e3 * t:7.1f} mm {1e3 * np.degrees(r):7.1f} mdeg  "
                     f"(with {a}, {b})")
    return lines


def accuracy(est_T: np.ndarray, seq: Sequence) -> dict[str, float]:
    """RMSE (m, no alignment), drift (%), KITTI t_err (%), SE(3) ATE (m) and the RMS of the
    one-frame RPE (translation mm, rotation millidegrees): the per-pair errors, whose sum
    the trajectory figures are, and which vary far less between drives of the same kind."""
    gt = seq.require_ground_truth()
    est = type(gt)(gt.t_s, est_T, gt.world, gt.body)
    err = np.linalg.norm(est_T[:, :3, 3] - gt.p_world_m, axis=1)
    seg = kitti_segment_errors(est, gt)
    t_err = 100 * float(np.mean(seg.t_err_per_m)) if len(seg.t_err_per_m) else float("nan")
    r = rpe(est, gt)
    end_rot = np.degrees(float(np.linalg.norm(so3_log(gt.T_world_body[-1, :3, :3].T
                                                      @ est_T[-1, :3, :3]))))
    return {"rmse": float(np.sqrt(np.mean(err**2))), "drift": drift_pct(est, gt),
            "end_rot_deg": end_rot,
            "t_err": t_err, "ate": ate(est, gt, "se3")["ate_se3_rmse_m"],
            "rpe_mm": 1e3 * float(np.sqrt(np.mean(r["trans_m"] ** 2))),
            "rpe_mdeg": 1e3 * float(np.degrees(np.sqrt(np.mean(r["rot_rad"] ** 2)))),
            **real_truth(est, seq)}


def real_truth(est: Trajectory, seq: Sequence) -> dict[str, float]:
    """RMSE and drift against the real truth only, as the pipeline scores by default
    (``metrics.filled_truth=drop``): without the frames whose OXTS record the logger
    filled in, the estimate anchored at the first real one. Empty when none is filled."""
    filled = seq.oxts.filled_mask() if seq.oxts is not None else None
    if filled is None or not filled.any() or len(filled) != len(est):
        return {}
    gt = seq.require_ground_truth().slice(~filled)
    anchored = anchor_at_first(est, gt).slice(~filled)
    err = position_error_m(anchored, gt)
    return {"rmse_real": float(np.sqrt(np.mean(err**2))), "drift_real": drift_pct(anchored, gt),
            "first_real": int(np.argmin(filled))}


def klt_variant(spec: str) -> tuple[str, tuple[str, str | None, tuple[str, ...]]]:
    """A preset from ``vo=klt`` with Hydra overrides (comma-separated), e.g.
    ``vo.features.err_ratio=3,vo.refine.inlier_ratio=2``; a key the KLT preset does not
    read fails as on the command line."""
    return f"klt {spec}", ("klt", None, tuple(spec.split(",")))


def variant(spec: str) -> tuple[str, tuple[str, str | None, tuple[str, ...]]]:
    """A preset from any ``conf/vo`` option with Hydra overrides, ``VO:OVERRIDES`` (the
    overrides comma-separated), e.g. ``klt_f2f:vo.features.levels=5``."""
    vo, colon, overrides = spec.partition(":")
    if not colon or not vo:
        raise SystemExit(f"--variant: {spec!r} is not VO:OVERRIDES (klt_f2f:vo.features.levels=5)")
    return spec, (vo, None, tuple(overrides.split(",")))


def stage_times_s(frames: StereoFrames, calib: StereoCalib, vo: VoParams,
                  depth: DepthParams) -> dict[str, float]:
    """CPU seconds per frame of each stage of ``run_vo`` (the functions it calls, wrapped)."""
    clock = time.process_time
    acc: dict[str, float] = {}
    active: list[str] = []

    def wrap(name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        def timed(*args: Any, **kwargs: Any) -> Any:
            if active:  # nested call: counted in the outer stage
                return fn(*args, **kwargs)
            active.append(name)
            t0 = clock()
            try:
                return fn(*args, **kwargs)
            finally:
                acc[name] = acc.get(name, 0.0) + clock() - t0
                active.pop()
        return timed

    targets = [
        (frames, "pair", "image read"),
        (vo_frame, "detect", "detect / track"),
        (vo_frame, "keypoint_disparity_px", "stereo matching"),
        (vo_pose, "_match_pair", "temporal matching"),
        (vo_pose, "estimate_pose_pnp", "PnP RANSAC"),
        (vo_pose, "refine_stereo_ba", "stereo BA"),
    ]
    saved = [(obj, attr, getattr(obj, attr)) for obj, attr, _ in targets]
    try:
        for obj, attr, name in targets:
            object.__setattr__(obj, attr, wrap(name, getattr(obj, attr)))
        t0 = clock()
        run_vo(frames, calib, vo, depth)
        total = clock() - t0
    finally:
        for obj, attr, fn in saved:
            object.__setattr__(obj, attr, fn)
    acc["other"] = total - sum(acc.values())
    acc["total"] = total
    return {k: v / len(frames) for k, v in acc.items()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    repo = Path(__file__).resolve().parents[1]
    ap.add_argument("--data", type=Path, default=repo.parent / "shared" / "data" / "kitti")
    ap.add_argument("--drives", nargs="*", default=list(DRIVES))
    ap.add_argument("--synthetic-cache", type=Path, default=repo / "outputs" / "cache")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--presets", nargs="*", default=list(PRESETS))
    ap.add_argument("--klt-variant", action="append", default=[],
                    help="add a preset: vo=klt with comma-separated overrides (repeatable), "
                         "e.g. vo.features.err_ratio=3,vo.refine.inlier_ratio=2")
    ap.add_argument("--variant", action="append", default=[],
                    help="add a preset: a conf/vo option with comma-separated overrides, "
                         "VO:OVERRIDES (repeatable), e.g. klt_f2f:vo.features.levels=5")
    ap.add_argument("--no-stages", action="store_true")
    ap.add_argument("--no-heap-pad", action="store_true",
                    help="leave glibc's heap trimming as it is (the CLI keeps a pad: "
                         "odofuse._malloc)")
    ap.add_argument("--hat", action="store_true",
                    help="ground-truth-free per-pair errors (three-cornered hat against "
                         "SIFT+SGBM and ORB+sparse, which are added to the presets)")
    ap.add_argument("--stages-preset", nargs="*", default=[DEFAULT, SIFT],
                    choices=list(PRESETS),
                    help="presets of the per-stage breakdown (default: the pipeline default "
                         "and SIFT+SGBM)")
    args = ap.parse_args()
    for name, options in [*map(klt_variant, args.klt_variant), *map(variant, args.variant)]:
        PRESETS[name] = options
        args.presets.append(name)
    hat_refs = (SIFT, "fast (ORB+sparse)")
    if args.hat:
        args.presets += [p for p in hat_refs if p not in args.presets]
    args.drives = expand_drives(args.drives)
    rows: dict[str, dict[str, dict[str, float]]] = {}
    cv2.setNumThreads(1)
    if not args.no_heap_pad:
        keep_heap_pad()  # as the CLI does for its processes (odofuse._malloc)
    print(f"heap pad {'off' if args.no_heap_pad else 'on'}; "
          f"cv2.setNumThreads(1), best of {args.repeat}; RMSE without alignment, ATE after "
          "SE(3) alignment, t_err: KITTI devkit (NaN below 100 m)")
    for drive in args.drives:
        seq = load_drive(drive, args.data, args.synthetic_cache)
        frames, calib = seq.require_frames(), seq.require_calib()
        path_m = seq.require_ground_truth().path_length_m()
        print(f"\n{drive}: {len(frames)} frames, GT path {path_m:.1f} m")
        w = max(20, *(len(n) + 1 for n in args.presets))
        print(f"{'preset':<{w}}{'wall s/f':>9}{'cpu s/f':>9}{'Hz(cpu)':>8}{'RMSE m':>8}"
              f"{'drift %':>8}{'t_err %':>8}{'ATE m':>8}{'RPE mm':>7}{'mdeg':>6}"
              f"{'end deg':>8}{'failed':>7}{'inliers':>8}")
        cpu_of: dict[str, float] = {}
        traj: dict[str, Trajectory] = {}
        rows[drive] = {}
        for name in args.presets:
            vo, depth = preset(name)
            walls, cpus = [], []
            for _ in range(args.repeat):
                t0, c0 = time.perf_counter(), time.process_time()
                res = run_vo(frames, calib, vo, depth)
                walls.append((time.perf_counter() - t0) / len(frames))
                cpus.append((time.process_time() - c0) / len(frames))
            cpu_of[name] = min(cpus)
            m = accuracy(res.T_first_cam0(), seq)
            rows[drive][name] = m
            traj[name] = Trajectory(seq.t_s, res.T_first_cam0(), "cam0_first", "cam0")
            print(f"{name:<{w}}{min(walls):>9.3f}{min(cpus):>9.3f}{1 / min(cpus):>8.1f}"
                  f"{m['rmse']:>8.3f}{m['drift']:>8.3f}{m['t_err']:>8.2f}{m['ate']:>8.3f}"
                  f"{m['rpe_mm']:>7.1f}{m['rpe_mdeg']:>6.1f}{m['end_rot_deg']:>8.3f}"
                  f"{res.n_failed:>7d}{res.n_inliers.mean():>8.0f}", flush=True)
        real = {k: m for k, m in rows[drive].items() if "rmse_real" in m}
        if real:
            first = next(iter(real.values()))["first_real"]
            print(f"{drive} against its real truth only (frames {first}-{len(frames) - 1}, "
                  f"anchored at frame {first}; the pipeline's default scoring): " + ", ".join(
                      f"{k} RMSE {m['rmse_real']:.3f} m, drift {m['drift_real']:.3f} %"
                      for k, m in real.items()))
        if YARDSTICK in cpu_of:
            ratios = ", ".join(f"{k} {v / cpu_of[YARDSTICK]:.2f}" for k, v in cpu_of.items())
            print(f"CPU time / {YARDSTICK}: {ratios}")
        if args.hat:
            print(f"{drive}: per-pair error without ground truth (three-cornered hat)")
            print("\n".join(hat_lines(traj, *hat_refs)))
    print("\n".join(world_summary(rows)))
    print("\n".join(default_against_sift(rows)))
    if not args.no_stages:
        seq = load_drive("06", args.data, args.synthetic_cache)
        for name in args.stages_preset:
            vo, depth = preset(name)
            print(f"\n{name} on KITTI 06, CPU ms per frame by stage:")
            for stage, s in stage_times_s(seq.require_frames(), seq.require_calib(), vo,
                                          depth).items():
                print(f"  {stage:<22}{1000 * s:>7.1f}")


if __name__ == "__main__":
    main()
