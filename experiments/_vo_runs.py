"""The experiments' shared loop: the pipeline up to ``vo`` on each stereo drive of
``benchmarks/bench_fusion_drives.py`` (shared cache), and the command-line options it reads."""

from __future__ import annotations

import argparse
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]


def add_drive_options(ap: argparse.ArgumentParser) -> None:
    """``--drives``, ``--data`` and ``--cache``, as both experiments read them."""
    ap.add_argument("--drives", default="synthetic,kitti06,raw0039,raw0001")
    ap.add_argument("--data", type=Path, default=REPO.parent / "shared" / "data" / "kitti")
    ap.add_argument("--cache", type=Path, default=REPO / "outputs" / "cache")


def vo_runs(args: argparse.Namespace,
            steps: tuple[str, ...] = ("vo", "dataset")) -> Iterator[tuple[Any, dict]]:
    """``(drive, artifacts)`` with the artifacts of ``steps`` (the ``vo`` and ``dataset`` ones
    by default) of each drive named in ``args.drives``, in the benchmark's order."""
    import bench_fusion_drives as bench

    from odofuse.pipeline.app import execute

    wanted = args.drives.split(",")
    for drive in bench.DRIVES:
        if drive.name not in wanted:
            continue
        with tempfile.TemporaryDirectory() as tmp:
            cfg = bench.compose(drive.words(args.data.resolve()), args.cache.resolve(),
                                Path(tmp))
            arts, _ = execute(cfg, steps)
        yield drive, arts
