"""The ``calibration`` step: each sensor's error sigma (from a truth, or a datasheet)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from odofuse.core.sigma import (
    SensorSigma,
    calibrate_on_drives,
    check_horizon_s,
    sigma_from_ground_truth,
    tracks_vs_truth,
)
from odofuse.core.sigma_datasheet import manufacturer_sigmas
from odofuse.core.types import Trajectory
from odofuse.data.sequence import Sequence
from odofuse.errors import ConfigError
from odofuse.fusion.models import fused_models
from odofuse.pipeline.artefacts import Calibration, GpsTrack, ImuTrack, VoTrack
from odofuse.pipeline.runner import StepContext
from odofuse.pipeline.steps._common import (
    NO_ORIENTATION_TRUTH,
    filled_records,
    level_truth_of,
    truth_has_orientation,
)

__all__ = ["calibration_step"]


def _tracks_vs_truth(dataset: Sequence, vo: VoTrack | None, imu: ImuTrack | None,
                     gps: GpsTrack | None) -> dict[str, tuple[Trajectory, Trajectory, str]]:
    """Per sensor: (track, ground truth in the same frames, kind) (:func:`tracks_vs_truth`).
    The IMU's is the dead reckoning the fused models with GPS start from (the cascades'
    IMU sigma weighs that track; :meth:`ImuTrack.for_model`)."""
    return tracks_vs_truth(
        vo.trajectory if vo is not None else None,
        dataset.require_ground_truth() if vo is not None else None,
        imu.for_model(True).trajectory if imu is not None else None,
        gps.trajectory if gps is not None else None,
        np.asarray(gps.jumped, dtype=bool) if gps is not None else None,
        level_truth_of(dataset), ~filled_records(dataset),
        None if truth_has_orientation(dataset) else dataset.ground_truth)


def calibration_step(dataset: Sequence, vo: VoTrack | None, imu: ImuTrack | None,
                     gps: GpsTrack | None, others: dict[str, dict[str, Any]],
                     cfg: Mapping[str, Any], ctx: StepContext) -> Calibration:
    """``calibration``: a sigma per sensor, from ground truth or from datasheet figures.

    With ``sigma=ground_truth`` each sensor is run alone and the std of its error against
    ground truth is taken (thesis 3.4/4.3/5.1): per-step increment errors for VO and IMU
    dead reckoning (VO's over ``sigma.vision_horizon_s``), absolute errors for GPS.
    ``others`` holds the upstream artefacts of the drives named by ``calibration.sequences``
    (a declared input of the DAG): calibrating on them leaks no ground truth of the
    evaluated drive.

    Fixes used as recorded (``gps.simulate=false``) take their GPS sigma, first to last,
    from: their stated covariance or ``gps.sigma_m`` (:func:`_recorded_sigma`), then the
    ground truth (``sigma=ground_truth``, where the drive has a truth to compare the fixes
    with), then the filter's innovations (no GPS sigma here: :func:`fusion_step`).
    """
    sensors = set(cfg["sensors"]["use"])
    source = cfg["sigma"]["source"]
    if dataset.ground_truth is None and not fused_models(sorted(sensors)):
        # nothing is fused, so no sigma is needed; without ground truth none can be measured
        return Calibration({}, "none", (), leakage=False,
                           detail={"note": "no ground truth: no sigma measured"})
    if source == "manufacturer":
        stated = None if gps is None or np.isnan(gps.sigma_enu_m[0]) else float(
            gps.sigma_enu_m[0])
        sigmas = manufacturer_sigmas(cfg["sigma"], stated, gps.detail if gps is not None else "")
        return Calibration(sigmas, "manufacturer", (), leakage=False)
    if source != "ground_truth":
        raise ConfigError(f"sigma.source: {source!r} is not ground_truth or manufacturer")
    about = cfg["sigma"].get("about", "zero")
    horizons_s = {"vision": check_horizon_s(cfg["sigma"].get("vision_horizon_s", 0.0))}
    if others:
        tracks = {name: _tracks_vs_truth(a["dataset"], a.get("vo"), a.get("imu"), a.get("gps"))
                  for name, a in others.items()}
        sigmas = _stated_gps_sigma(calibrate_on_drives(
            tracks, dataset.name, keep=sensors | {"gps"}, about=about,
            horizons_s=horizons_s), gps)
        return Calibration(sigmas, "ground_truth", tuple(others), leakage=False)
    sigmas = {s: sigma_from_ground_truth(est, ref, kind, about=about,
                                         horizon_s=horizons_s.get(s, 0.0))
              for s, (est, ref, kind) in _tracks_vs_truth(dataset, vo, imu, gps).items()}
    sigmas = _stated_gps_sigma(sigmas, gps)
    note = "calibrated on the evaluated drive (thesis practice)"
    if not truth_has_orientation(dataset):
        note += (f"; {NO_ORIENTATION_TRUTH}: the GPS is calibrated on its positions, the "
                 "IMU and vision (per-step increments, which need the attitude) are not")
    return Calibration(sigmas, "ground_truth", (dataset.name,), leakage=True,
                       detail={"note": note})


def _stated_gps_sigma(sigmas: dict[str, Any], gps: GpsTrack | None) -> dict[str, Any]:
    """``sigmas`` with the GPS sigma that recorded fixes state (their covariance,
    ``gps.sigma_m``) in place of the one measured against ground truth; without one, a
    measured sigma of 0 (fixes that are the truth itself, e.g. KITTI's with
    ``gps.simulate=false``) is left out, so the fusion step estimates one."""
    info = {} if gps is None else gps.info
    if gps is None or info.get("simulate", True):
        return sigmas
    if info.get("sigma_source") in ("covariance", "config"):
        return {**sigmas, "gps": SensorSigma(float(gps.sigma_enu_m[0]), None, "manufacturer",
                                             gps.detail)}
    if "gps" in sigmas and not sigmas["gps"].position_m > 0:
        return {k: v for k, v in sigmas.items() if k != "gps"}
    return sigmas
