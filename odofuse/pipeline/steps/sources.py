"""The ``dataset``, ``depth`` and ``vo`` steps: the drive and its visual odometry."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from odofuse.core.faults import (
    VisionFaults,
    vision_fault_frames,
)
from odofuse.core.types import Trajectory
from odofuse.data.open import open_dataset
from odofuse.data.sequence import Sequence
from odofuse.pipeline.artefacts import VoTrack
from odofuse.pipeline.codehash import module_fingerprint
from odofuse.pipeline.runner import StepContext
from odofuse.pipeline.schema import to_params
from odofuse.pipeline.steps._common import FRAME_FAULT, FRAME_OK, FRAME_SKIPPED, log
from odofuse.vision.source import StereoFeatureSource

__all__ = ["load_dataset", "dataset_key_config", "vision_settings", "depth_step", "vo_step"]


def load_dataset(cfg: Mapping[str, Any], ctx: StepContext) -> Sequence:
    """``dataset``: read (or, for ``synthetic``, generate once and read) the drive."""
    from odofuse.sim.params import SyntheticParams

    ds = cfg["dataset"]
    return open_dataset(ds, Path(cfg["paths.cache_dir"]),
                        to_params(SyntheticParams, ds["synthetic"]),
                        code=module_fingerprint("odofuse.sim.drive"),
                        n_jobs=int(cfg["runtime.threads"] or 1),
                        progress=lambda total: ctx.progress("dataset: render", total))


def dataset_key_config(sub: Mapping[str, Any]) -> dict[str, Any]:
    """The dataset step's key covers ``dataset`` only: where the cache lives changes no
    content (``runtime.threads``, the render processes, is in no step's key)."""
    return {"dataset": sub["dataset"]}


def vision_settings(cfg: Mapping[str, Any]) -> tuple[Any, Any]:
    from odofuse.pipeline.vision_params import depth_params, vo_params

    return vo_params(cfg["vo"]), depth_params(cfg["depth"])


def depth_step(dataset: Sequence, cfg: Mapping[str, Any], ctx: StepContext) -> Any:
    """``depth``: the stereo depth of every frame's keypoints, by the chosen method."""
    from odofuse.pipeline.vision_params import depth_params

    faults = to_params(VisionFaults, cfg["faults.vision"])
    return StereoFeatureSource(
        dataset.require_frames(), dataset.require_calib(), depth_params(cfg["depth"]),
        vision_fault_frames(dataset.t_s, faults), faults.mode, faults.on_bad_frame)


def vo_step(dataset: Sequence, depth: StereoFeatureSource, cfg: Mapping[str, Any],
            ctx: StepContext) -> VoTrack:
    """``vo``: frame-to-frame stereo VO (P3P-RANSAC + refinement) over the feature source."""
    from odofuse.vision.vo import run_vo_on_features

    vo, dp = vision_settings(cfg)
    source = dataclasses.replace(depth, depth=dp)
    skipped: list[int] = []

    def features(i: int, detector: Any = None, deferred: bool = False) -> Any:
        feats, skip = source.features(i, vo, detector, deferred)
        if skip:
            skipped.append(i)
        return feats

    bar = ctx.progress("vo", len(source))
    try:
        result = run_vo_on_features(len(source), features, dataset.require_calib(), vo,
                                    progress=bar.update,
                                    n_threads=int(cfg["runtime.threads"] or 1))
    finally:
        bar.close()
    traj = Trajectory(dataset.t_s, result.T_first_cam0(), world="cam0_first", body="cam0")
    if result.n_failed:
        log.warning("vo: %d of %d frame pairs failed (constant-velocity carried)",
                    result.n_failed, len(result))
    codes = np.where(depth.fault_frames, FRAME_FAULT, FRAME_OK).astype(np.uint8)
    codes[np.asarray(skipped, dtype=int)] = FRAME_SKIPPED
    return VoTrack(result, traj, codes)
