"""Seconds per frame of the synthetic drive generator (full KITTI-size stereo frames).

Usage: ``python benchmarks/bench_synthetic.py [--frames 30] [--seed 0]``. Prints wall and
CPU seconds per frame for the whole ``generate_drive`` (scene set-up, rendering both
cameras, PNG and OXTS writing) and for rendering alone. Run it with one thread for the
"one core" figure: ``OMP_NUM_THREADS=1 taskset -c 0 python benchmarks/bench_synthetic.py``.
``--long`` instead times the ``dataset=synthetic_long`` preset's rendering (half-size frames,
from mid-drive) with its terrain and, in the same process, the same frames on flat ground:
the cost of the terrain ray casting as a ratio.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

from odofuse._malloc import DEFAULT_TOP_PAD_MIB, HEAP_PAD_MIB, keep_heap_pad
from odofuse.sim.drive import _to_u8, generate_drive, render_stereo, synthetic_scene
from odofuse.sim.params import SyntheticParams


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=30)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1, help="OpenCV threads (default 1)")
    ap.add_argument("--long", action="store_true", help="time the synthetic_long preset")
    args = ap.parse_args()
    cv2.setNumThreads(args.threads)
    if args.long:
        _long(args.frames, args.seed)
        return
    params = SyntheticParams().with_parts(route={"n_frames": args.frames})
    padded = keep_heap_pad()  # as the CLI does for its processes (odofuse._malloc)
    with tempfile.TemporaryDirectory() as tmp:
        w0, c0 = time.perf_counter(), time.process_time()
        generate_drive(Path(tmp), params, np.random.default_rng(args.seed))
        wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    scene = synthetic_scene(params, np.random.default_rng(args.seed))
    n = params.route.n_frames
    print(f"frames={n} image={params.camera.image_width_px}x{params.camera.image_height_px} "
          f"boxes={len(scene.world.yaw_rad)}")
    print(f"generate_drive: {wall / n:.3f} s/frame wall, {cpu / n:.3f} s/frame cpu "
          f"(heap pad {'on' if padded else 'off'})")
    walls = []
    for pad_mib, name in ((DEFAULT_TOP_PAD_MIB, "off"), (HEAP_PAD_MIB, "on")):
        keep_heap_pad(pad_mib)
        t0, c0 = time.perf_counter(), os.times()
        for k in range(n):
            render_stereo(scene, k)
        c1 = os.times()
        walls.append(time.perf_counter() - t0)
        print(f"render only, heap pad {name:3s}: {walls[-1] / n:.3f} s/frame wall, "
              f"{(c1.user - c0.user) / n:.3f} user, {(c1.system - c0.system) / n:.3f} system")
    print(f"heap pad speed-up of rendering: {walls[0] / walls[1]:.2f}x")
    _png(scene, params)


def _png(scene, params: SyntheticParams) -> None:  # noqa: ANN001 - SyntheticScene
    """PNG encoding of noisy frames: zlib level 3 with the default strategy (before) vs
    with run-length matching (``write_gray_png``), same images, same process."""
    rng = np.random.default_rng(1)
    n = params.route.n_frames
    imgs = [_to_u8(render_stereo(scene, k)[0], params.camera.noise_std_dn, rng)
            for k in range(0, n, max(n // 5, 1))]
    rows = []
    rle = [cv2.IMWRITE_PNG_STRATEGY, cv2.IMWRITE_PNG_STRATEGY_RLE]
    for name, extra in (("level 3", []), ("level 3 + RLE", rle)):
        t0, size = time.perf_counter(), 0
        for _ in range(3):
            for img in imgs:
                size += len(cv2.imencode(".png", img, [cv2.IMWRITE_PNG_COMPRESSION, 3, *extra])[1])
        n = 3 * len(imgs)
        rows.append(((time.perf_counter() - t0) / n, size / n))
        print(f"png {name:14s} {rows[-1][0] * 1e3:6.1f} ms/image  {rows[-1][1] / 1024:6.0f} KiB")
    print(f"png speed-up {rows[0][0] / rows[1][0]:.2f}x, size ratio {rows[1][1] / rows[0][1]:.2f}")


def _long(frames: int, seed: int) -> None:
    from odofuse.pipeline.presets import synthetic_preset

    base = synthetic_preset("synthetic_long")
    rates = {}
    n, cam = base.route.n_frames, base.camera
    for label, grade in (("terrain", base.route.max_grade_pct), ("flat", 0.0)):
        scene = synthetic_scene(base.with_parts(route={"max_grade_pct": grade}),
                                np.random.default_rng(seed))
        ks = np.linspace(200, n - 200, frames).astype(int)
        w0, c0 = time.perf_counter(), time.process_time()
        for k in ks:
            render_stereo(scene, int(k))
        rates[label] = ((time.perf_counter() - w0) / frames, (time.process_time() - c0) / frames)
        print(f"synthetic_long {label:7s} image={cam.image_width_px}x{cam.image_height_px}: "
              f"{rates[label][0]:.3f} s/pair wall, {rates[label][1]:.3f} s/pair cpu")
    print(f"terrain / flat cpu: {rates['terrain'][1] / rates['flat'][1]:.2f}x; the preset's "
          f"{n} pairs: {n * rates['terrain'][1]:.0f} s cpu")


if __name__ == "__main__":
    main()
