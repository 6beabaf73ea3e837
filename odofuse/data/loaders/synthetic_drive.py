"""The synthetic drive as a dataset: generated once into a cache folder (KITTI raw layout),
then read back with the KITTI raw reader."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import math
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from odofuse.core.noise import imu_grade
from odofuse.core.types import Trajectory
from odofuse.data.loaders.common import Fingerprint, rebase
from odofuse.data.loaders.kitti_raw import load_kitti_raw
from odofuse.data.sequence import Sequence
from odofuse.errors import DataFormatError
from odofuse.io import kitti
from odofuse.io.locks import hold_shared
from odofuse.sim.drive import CAMERA_POSES_FILE, GENERATOR_VERSION, generate_drive
from odofuse.sim.params import SyntheticParams

__all__ = ["gyro_density", "load_synthetic", "synthetic_key"]

log = logging.getLogger("odofuse")


def synthetic_key(params: SyntheticParams, seed: int, code: str = "") -> str:
    """sha256 of canonical JSON over the parameters, the seed, the generator version and
    ``code``, a fingerprint of the generator's code (the pipeline passes one, so that a
    changed renderer regenerates the drive)."""
    doc = {"params": dataclasses.asdict(params), "seed": int(seed), "version": GENERATOR_VERSION}
    if code:
        doc["code"] = code
    return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def load_synthetic(cache_dir: Path, params: SyntheticParams, seed: int,
                   code: str = "", n_jobs: int = 1, first: int = 0, last: int | None = None,
                   step: int = 1, progress: Callable[[int], Any] | None = None) -> Sequence:
    """Generate (once) and load the synthetic drive of ``params`` and ``seed``.

    The drive lives in ``cache_dir/synthetic/<synthetic_key>/`` in KITTI raw layout. It is
    written atomically: generated into a temporary folder beside the target, then renamed;
    when another process created the target meanwhile, ours is discarded. While this
    process runs it holds the drive's ``.lock-<key>`` shared (the images are read lazily;
    the cache pruner skips a held drive) until :func:`odofuse.io.locks.release_held`. It is
    read back
    with :func:`load_kitti_raw`, the reader of real data (frames ``first..last`` by
    ``step``). A drive with frame jitter or a camera-IMU calibration error holds its true
    camera poses (``poses_cam0.txt``, at the camera times): they replace the OXTS poses
    turned through the written ``T_cam0_imu``.
    ``progress(total)``, called only when the drive is generated, makes a bar with
    ``update(n)`` and ``close()`` for its frames.
    """
    parent = Path(cache_dir) / "synthetic"
    target = parent / synthetic_key(params, seed, code)
    # the images are read lazily, for as long as this process runs: the cache pruner
    # (odofuse mode=cache) leaves a drive alone while its lock is held
    hold_shared(parent / f".lock-{target.name}")
    if not target.is_dir():
        parent.mkdir(parents=True, exist_ok=True)
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name[:12]}.", dir=parent))
        log.info("dataset: generating the synthetic drive (%d stereo frames) in %s",
                 params.route.n_frames, target)
        bar = None
        try:
            bar = progress(params.route.n_frames) if progress is not None else None
            generate_drive(tmp, params, np.random.default_rng(seed), n_jobs=n_jobs,
                           progress=bar.update if bar is not None else None)
            doc = {"params": dataclasses.asdict(params), "seed": int(seed),
                   "version": GENERATOR_VERSION}
            (tmp / "manifest.json").write_text(json.dumps(doc, sort_keys=True, indent=1))
            os.rename(tmp, target)
        except OSError:
            if not target.is_dir():
                shutil.rmtree(tmp, ignore_errors=True)
                raise
        finally:
            if bar is not None:
                bar.close()
            shutil.rmtree(tmp, ignore_errors=True)
    _touch(target)
    geo = params.geo
    seq = load_kitti_raw(target, geo.date, geo.drive, first, last, step)
    drive_dir = target / geo.date / f"{geo.date}_drive_{geo.drive}_sync"
    idx = first + step * np.arange(len(seq.t_s))  # the selection load_kitti_raw checked
    seq = _camera_time_truth(seq, drive_dir / CAMERA_POSES_FILE, idx)
    # the drive's own IMU class (a "custom" IMU has none), how its rates are sampled and
    # their noise density
    grade = None if params.imu.grade == "custom" else params.imu.grade
    return dataclasses.replace(seq, name=f"synthetic/seed{seed}", source=f"{target}",
                               imu_grade=grade, imu_rates=params.imu.rates,
                               imu_gyro_noise_density_radps_per_sqrt_hz=gyro_density(params))


def gyro_density(params: SyntheticParams) -> float | None:
    """The white-noise density of the drive's gyro records (rad/s/sqrt(Hz)): its grade's
    angle random walk, or a custom IMU's per-sample std times ``sqrt(1 / route.rate_hz)``;
    None for a custom IMU without noise (no density to weigh it by)."""
    imu = params.imu
    if imu.grade != "custom":
        return imu_grade(imu.grade).gyro_density_radps_per_sqrt_hz
    density = imu.gyro_noise_std_radps * math.sqrt(1.0 / params.route.rate_hz)
    return density if density > 0 else None


def _touch(folder: Path) -> None:
    """Mark ``folder`` as used now (its mtime: the cache pruner removes the least recently
    used first); a read-only cache is left as it is."""
    try:
        os.utime(folder)
    except OSError:
        pass


def _camera_time_truth(seq: Sequence, path: Path, idx: np.ndarray) -> Sequence:
    """``seq`` with its ground truth read from ``path`` (KITTI poses of every frame at the
    camera times) for the selected frames ``idx``, when that file exists."""
    if not path.is_file() or seq.ground_truth is None or seq.frames is None:
        return seq
    T = kitti.read_poses(path)
    if len(T) <= int(idx[-1]):
        raise DataFormatError(f"{len(T)} poses but frame {idx[-1]} selected", path)
    fp = Fingerprint()
    fp.data({"base": seq.fingerprint})
    fp.file(path)
    gt = Trajectory(seq.t_s, rebase(T[idx]), "cam0_first", "cam0")
    return dataclasses.replace(seq, ground_truth=gt, fingerprint=fp.hexdigest())
