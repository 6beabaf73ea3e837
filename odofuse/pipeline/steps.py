"""The step functions named in ``pipelines/odometry.yaml``.

Each is a pure function ``(inputs..., cfg, ctx) -> artefact``: ``cfg`` is the step's own
resolved config subtree (the keys declared for it), ``ctx`` only carries progress bars and
logging. They adapt plain config to the library's parameter dataclasses and call the
library; the runner does the caching.
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from odofuse.core.consistency import PositionCovariance, output_covariance
from odofuse.core.faults import (
    FRAME_CODES,
    FaultParams,
    GpsFaults,
    ImuFaults,
    VisionFaults,
    apply_gps_faults,
    apply_imu_faults,
    fault_record,
    vision_fault_frames,
)
from odofuse.core.frames import geo_reference, level_truth, register_truths, to_output_frame
from odofuse.core.geometry import inv_T
from odofuse.core.gnss import (
    GpsParams,
    drop_fixes_at,
    gps_trajectory,
    recorded_gps,
    resolve_simulate,
    simulate_gps,
)
from odofuse.core.gnss_fixes import covariance_sigma_enu_m, fixes_in_level_frame, known_covariance
from odofuse.core.imu import ImuParams, hold_filled_samples, imu_mounting, run_dead_reckoning
from odofuse.core.metrics import MetricsParams, anchor_at_first, infer_vertical_axis, truth_quality
from odofuse.core.mounting import to_car_frame
from odofuse.core.scoring import evo_commands, score_models
from odofuse.core.sigma import (
    SensorSigma,
    calibrate_on_drives,
    manufacturer_sigmas,
    sigma_from_ground_truth,
    tracks_vs_truth,
)
from odofuse.core.types import Trajectory
from odofuse.data.open import open_dataset
from odofuse.data.sequence import Sequence
from odofuse.errors import ConfigError, DataFormatError, MissingDataError
from odofuse.fusion.models import CAUSAL, causal_track, fused_models
from odofuse.pipeline.artefacts import Calibration, GpsTrack, ImuTrack, VoTrack
from odofuse.pipeline.codehash import module_fingerprint
from odofuse.pipeline.fusion_params import fusion_params, platform_settings
from odofuse.pipeline.runner import StepContext
from odofuse.pipeline.schema import to_params
from odofuse.vision.source import StereoFeatureSource

__all__ = [
    "load_dataset",
    "depth_step",
    "vo_step",
    "gps_step",
    "imu_step",
    "calibration_step",
    "fusion_step",
    "metrics_step",
    "report_step",
]

log = logging.getLogger("odofuse")

# Independent random streams per step, all derived from the config's ``seed``.
_STREAM = {"gps": 11, "gps_faults": 12, "imu_faults": 21, "fusion": 31}

# Codes of ``VoTrack.fault_frames`` (uint8 per frame; core.faults.fault_record reads them).
FRAME_OK, FRAME_FAULT, FRAME_SKIPPED = FRAME_CODES["ok"], FRAME_CODES["fault"], \
    FRAME_CODES["skipped"]


def _rng(seed: int, stream: str) -> np.random.Generator:
    return np.random.default_rng([int(seed), _STREAM[stream]])


# ---------------------------------------------------------------------------- dataset
def load_dataset(cfg: Mapping[str, Any], ctx: StepContext) -> Sequence:
    """``dataset``: read (or, for ``synthetic``, generate once and read) the drive."""
    from odofuse.data.synthetic import SyntheticParams

    ds = cfg["dataset"]
    return open_dataset(ds, Path(cfg["paths.cache_dir"]),
                        to_params(SyntheticParams, ds["synthetic"]),
                        code=module_fingerprint("odofuse.data.synthetic"),
                        n_jobs=int(cfg["runtime.threads"] or 1),
                        progress=lambda total: ctx.progress("dataset: render", total))


def dataset_key_config(sub: Mapping[str, Any]) -> dict[str, Any]:
    """The dataset step's key covers ``dataset`` only: where the cache lives changes no
    content (``runtime.threads``, the render processes, is in no step's key)."""
    return {"dataset": sub["dataset"]}


# ------------------------------------------------------------------------------ vision
def _vision_params(cfg: Mapping[str, Any]) -> tuple[Any, Any]:
    from odofuse.vision.depth import DepthParams
    from odofuse.vision.vo import VoParams

    return to_params(VoParams, cfg["vo"]), to_params(DepthParams, cfg["depth"])


def depth_step(dataset: Sequence, cfg: Mapping[str, Any], ctx: StepContext) -> Any:
    """``depth``: the stereo depth of every frame's keypoints (SGBM, BM or sparse)."""
    from odofuse.vision.depth import DepthParams

    faults = to_params(VisionFaults, cfg["faults.vision"])
    return StereoFeatureSource(
        dataset.require_frames(), dataset.require_calib(), to_params(DepthParams, cfg["depth"]),
        vision_fault_frames(dataset.t_s, faults), faults.mode, faults.on_bad_frame)


def vo_step(dataset: Sequence, depth: StereoFeatureSource, cfg: Mapping[str, Any],
            ctx: StepContext) -> VoTrack:
    """``vo``: frame-to-frame stereo VO (P3P-RANSAC + refinement) over the feature source."""
    from odofuse.vision.vo import run_vo_on_features

    vo, dp = _vision_params(cfg)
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


# --------------------------------------------------------------------------------- gps
def gps_step(dataset: Sequence, cfg: Mapping[str, Any], ctx: StepContext) -> GpsTrack | None:
    """``gps``: the fixes the filters use. The dataset's, or an NMEA log's
    (``gps.nmea_path``); degraded to the configured service class where they are a truth
    (``gps.simulate``, by default for KITTI and the synthetic drives), else used as
    recorded. Outages and injected faults apply either way. None for a dataset without
    GPS (EuRoC), where the run has no gps sensor and the IMU starts from another source
    (both checked before the run)."""
    params = to_params(GpsParams, cfg["gps"])
    nmea: dict[str, Any] | None = None
    if params.nmea_path is not None:
        truth, nmea = _nmea_fixes(dataset, params)
    elif dataset.gps is None:
        return None
    else:
        truth = dataset.require_gps()
    simulate = resolve_simulate(params.simulate, dataset.name.split("/")[0], nmea is not None)
    if simulate:
        noisy = simulate_gps(truth, params, _rng(cfg["seed"], "gps"))
    else:
        noisy = recorded_gps(truth, params)
    filled = _filled(dataset) if nmea is None else np.zeros(len(dataset.t_s), bool)
    if filled.any():
        # a record the logger filled in is not a fix: the receiver had none to report
        noisy = drop_fixes_at(noisy, truth.t_s[filled])
    faults = to_params(GpsFaults, cfg["faults.gps"])
    noisy, jumped = apply_gps_faults(noisy, faults, float(dataset.t_s[0]),
                                     _rng(cfg["seed"], "gps_faults"))
    if len(noisy) < 2:
        raise MissingDataError("gps: fewer than 2 fixes left after outages")
    removed = (f"{len(truth) - len(noisy)} fixes removed ({int(filled.sum())} of records the "
               f"logger filled in); {int(jumped.sum())} jumps")
    info: dict[str, Any] = {"simulate": simulate, "source": "dataset" if nmea is None
                            else "nmea"}
    if nmea is not None:
        info["nmea"] = nmea
    if simulate:
        detail = (f"{params.service} quoted in {params.accuracy_unit}: per-axis sigma "
                  f"{params.sigma_horizontal_m:.3f} m; {removed}")
        info["sigma_source"] = "simulated"
        return GpsTrack(noisy, gps_trajectory(noisy), params.sigma_enu_m, jumped, detail, info)
    sigma, info["sigma_source"], info["n_with_covariance"] = _recorded_sigma(noisy, params)
    stated = {"covariance": "the median of the fixes' stated covariances",
              "config": "gps.sigma_m", "unknown": "none stated"}[info["sigma_source"]]
    detail = (f"{info['source']} fixes used as recorded ({info['n_with_covariance']} with a "
              f"stated covariance); per-axis sigma {stated}"
              + ("" if np.isnan(sigma[0]) else f": {sigma[0]:.3f} m") + f"; {removed}")
    return GpsTrack(noisy, gps_trajectory(noisy), sigma, jumped, detail, info)


def _recorded_sigma(fixes: Any, params: GpsParams) -> tuple[np.ndarray, str, int]:
    """(3,) ENU sigma of recorded fixes (for those stating no covariance, and for the
    estimators that take one sigma), its source and how many fixes state a covariance:
    ``gps.sigma_m`` where given, else the median of the stated covariances, else unknown
    (NaN: from ground truth or the innovations, :func:`calibration_step`, :func:`fusion_step`)."""
    n_cov = int(known_covariance(fixes.cov_enu_m2).sum())
    if params.sigma_m is not None:
        return params.sigma_enu_m, "config", n_cov
    stated = covariance_sigma_enu_m(fixes.cov_enu_m2)
    if stated is not None:
        return stated, "covariance", n_cov
    return np.full(3, np.nan), "unknown", n_cov


def _nmea_fixes(dataset: Sequence, params: GpsParams) -> tuple[Any, dict[str, Any]]:
    """The fixes of the NMEA log ``gps.nmea_path`` on the dataset's clock and in its level
    frame (about the dataset's first fix; the log's first fix without one), those inside
    the drive's time span (half a frame either side), and a record of the reading."""
    from odofuse.io.nmea import read_nmea

    nmea = read_nmea(str(params.nmea_path), params.nmea_on_bad_sentence)
    t0 = params.nmea_t0_unix_s if params.nmea_t0_unix_s is not None else dataset.t0_unix_s
    if t0 is None:
        raise ConfigError(f"gps.nmea_t0_unix_s: {dataset.name} keeps no absolute time, so the "
                          f"fixes of {nmea.path} (UTC) cannot be put on its clock; give the UTC "
                          "time (s since the Unix epoch) of its first frame")
    t = nmea.t_unix_s - float(t0)
    t_s = np.asarray(dataset.t_s, float)
    half = 0.5 * float(np.median(np.diff(t_s))) if len(t_s) > 1 else 0.0
    inside = (t >= t_s[0] - half) & (t <= t_s[-1] + half)
    if inside.sum() < 2:
        raise MissingDataError(
            f"gps.nmea_path: {int(inside.sum())} of the {len(nmea)} fixes of {nmea.path} fall "
            f"inside the drive ({float(t0) + t_s[0]:.2f}-{float(t0) + t_s[-1]:.2f} s UTC; the "
            f"log covers {nmea.t_unix_s[0]:.2f}-{nmea.t_unix_s[-1]:.2f} s): check "
            "gps.nmea_t0_unix_s")
    own = dataset.gps is not None and len(dataset.gps) > 0
    origin = (dataset.gps.lla_deg_deg_m[0] if dataset.gps is not None and own
              else nmea.lla_deg_deg_m[inside][0])
    fixes = fixes_in_level_frame(t[inside], nmea.lla_deg_deg_m[inside], origin)
    record = {"path": nmea.path, "t0_unix_s": float(t0), "counts": dict(nmea.counts),
              "outside_drive": int((~inside).sum()), "bad_lines": list(nmea.bad_lines),
              "origin": "the dataset's first fix" if own else "the log's first fix"}
    log.info("gps: %s: %d fixes inside the drive, %d outside, %d without a fix, %d bad lines "
             "skipped", nmea.path, len(fixes), record["outside_drive"], nmea.counts["no_fix"],
             nmea.counts["bad"])
    return fixes, record


def gps_key_config(sub: Mapping[str, Any]) -> dict[str, Any]:
    """The gps step's key: its config, and the content (sha256) of the NMEA log
    ``gps.nmea_path`` when one is given (an edited log is a new key)."""
    import hashlib

    out = dict(sub)
    path = (sub.get("gps") or {}).get("nmea_path")
    if path:
        try:
            digest = hashlib.sha256(Path(path).read_bytes()).hexdigest()
        except OSError as exc:
            raise DataFormatError(f"gps.nmea_path: cannot read the NMEA log: "
                                  f"{exc.strerror or exc}", path) from exc
        out["nmea_sha256"] = digest
    return out


# --------------------------------------------------------------------------------- imu
def _filled(dataset: Sequence) -> np.ndarray:
    """(N,) bool: OXTS records the logger filled in (all False when unknown or no OXTS)."""
    if dataset.oxts is None:
        return np.zeros(len(dataset.t_s), bool)
    return dataset.oxts.filled_mask()


def _truth_orientation(dataset: Sequence) -> bool:
    """Whether the dataset's truth has an orientation (``Sequence.truth_has_orientation``)."""
    return bool(getattr(dataset, "truth_has_orientation", True))


NO_ORIENTATION_TRUTH = "positions only: no orientation truth"
"""``metrics.json`` ``info.truth`` of a truth of positions only (a NavSatFix reference)."""


def _level_truth(dataset: Sequence) -> Trajectory | None:
    if dataset.gps is None or dataset.oxts is None:
        return dataset.truth_level  # a truth without GPS (EuRoC), or None
    return level_truth(dataset.gps, dataset.oxts.rpy_rad)


def imu_step(dataset: Sequence, gps: GpsTrack | None, cfg: Mapping[str, Any],
             ctx: StepContext) -> ImuTrack:
    """``imu``: rest bias, initial state from the stated source, dead reckoning."""
    params = to_params(ImuParams, cfg["imu"])
    filled = _filled(dataset)
    samples = dataset.require_imu()
    if filled.any():
        samples = hold_filled_samples(samples, filled)
    samples = apply_imu_faults(samples, to_params(ImuFaults, cfg["faults.imu"]),
                               _rng(cfg["seed"], "imu_faults"))
    gt = v_enu = None
    if params.init_source == "ground_truth":
        gt = _level_truth(dataset)
        if gt is None:
            raise MissingDataError("imu.init_source=ground_truth: the dataset has no OXTS truth"
                                   + ("" if _truth_orientation(dataset) else
                                      f" ({NO_ORIENTATION_TRUTH})"))
        v_enu = dataset.oxts.v_enu_mps if dataset.oxts is not None else None
    fixes = gps.fixes if gps is not None else None
    # the samples in the car frame (the frame of the tracks): given or estimated mounting
    mounting = imu_mounting(samples, params, fixes)
    samples = to_car_frame(samples, mounting)
    dr = run_dead_reckoning(samples, params, gps=fixes, ground_truth=gt, v_enu_mps=v_enu)
    dr = dataclasses.replace(dr, mounting=mounting)
    return ImuTrack(samples, dr, filled if filled.any() else None)


# ------------------------------------------------------------------------- calibration
def _tracks_vs_truth(dataset: Sequence, vo: VoTrack | None, imu: ImuTrack | None,
                     gps: GpsTrack | None) -> dict[str, tuple[Trajectory, Trajectory, str]]:
    """Per sensor: (track, ground truth in the same frames, kind) (:func:`tracks_vs_truth`)."""
    return tracks_vs_truth(
        vo.trajectory if vo is not None else None,
        dataset.require_ground_truth() if vo is not None else None,
        imu.dead_reckoning.trajectory if imu is not None else None,
        gps.trajectory if gps is not None else None,
        np.asarray(gps.jumped, dtype=bool) if gps is not None else None,
        _level_truth(dataset), ~_filled(dataset),
        None if _truth_orientation(dataset) else dataset.ground_truth)


def calibration_step(dataset: Sequence, vo: VoTrack | None, imu: ImuTrack | None,
                     gps: GpsTrack | None, others: dict[str, dict[str, Any]],
                     cfg: Mapping[str, Any], ctx: StepContext) -> Calibration:
    """``calibration``: a sigma per sensor, from ground truth or from datasheet figures.

    With ``sigma=ground_truth`` each sensor is run alone and the std of its error against
    ground truth is taken (thesis 3.4/4.3/5.1): per-step increment errors for VO and IMU
    dead reckoning, absolute errors for GPS. ``others`` holds the upstream artefacts of the
    drives named by ``calibration.sequences`` (a declared input of the DAG): calibrating on
    them leaks no ground truth of the evaluated drive.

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
    if others:
        tracks = {name: _tracks_vs_truth(a["dataset"], a.get("vo"), a.get("imu"), a.get("gps"))
                  for name, a in others.items()}
        sigmas = _stated_gps_sigma(calibrate_on_drives(tracks, dataset.name,
                                                       keep=sensors | {"gps"}), gps)
        return Calibration(sigmas, "ground_truth", tuple(others), leakage=False)
    sigmas = {s: sigma_from_ground_truth(est, ref, kind)
              for s, (est, ref, kind) in _tracks_vs_truth(dataset, vo, imu, gps).items()}
    sigmas = _stated_gps_sigma(sigmas, gps)
    note = "calibrated on the evaluated drive (thesis practice)"
    if not _truth_orientation(dataset):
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


# ------------------------------------------------------------------------------ fusion
def _fusion_inputs(dataset: Sequence, vo: VoTrack | None, imu: ImuTrack | None,
                   gps: GpsTrack | None, calibration: Calibration,
                   use_speed: bool = False) -> Any:
    from odofuse.core.imu import ImuParams, initial_state
    from odofuse.fusion.inputs import FusionInputs

    if imu is not None:
        init = imu.dead_reckoning.init
    else:
        init = initial_state(dataset.require_imu(), ImuParams(), gps=gps.fixes)
    T_cam0_imu = dataset.calib.T_cam0_imu if dataset.calib is not None else None
    return FusionInputs(
        t_s=dataset.t_s, init=init, sigmas=dict(calibration.sigmas),
        imu=imu.samples if imu is not None else None,
        imu_track=imu.dead_reckoning.trajectory if imu is not None else None,
        vo_T_prev_curr=vo.result.T_prev_curr if vo is not None else None,
        vo_failed=vo.result.failed if vo is not None else None,
        vo_cov_prev_curr=vo.result.cov_prev_curr if vo is not None else None,
        T_cam0_imu=T_cam0_imu, gps=gps.fixes if gps is not None else None,
        imu_filled=imu.filled if imu is not None else None,
        speed=dataset.speed if use_speed else None)


def fusion_step(dataset: Sequence, vo: VoTrack | None, imu: ImuTrack | None,
                gps: GpsTrack | None, calibration: Calibration, cfg: Mapping[str, Any],
                ctx: StepContext) -> dict:
    """``fusion``: one estimate per fused sensor model (``fusion.estimator`` chooses how).

    Where the calibration gives no GPS sigma (recorded fixes that state none, on a drive
    without a truth to measure one against), it is estimated first
    (:func:`_estimated_gps_sigma`) and recorded in each result's
    ``info["gps_sigma_estimate"]``."""
    from odofuse.fusion import run_fusion

    params, constraints = platform_settings(fusion_params(cfg["fusion"]), dataset.platform)
    sensors = list(cfg["sensors"]["use"])
    if not fused_models(sensors):
        return {}  # one sensor: nothing to fuse
    if "speed" in sensors and dataset.speed is None:
        raise MissingDataError(f"{dataset.name}: sensors.use has speed, but the dataset has "
                               "no vehicle-speed records")
    inputs = _fusion_inputs(dataset, vo, imu, gps, calibration, "speed" in sensors)
    with_gps = [m for m in fused_models(sensors) if "gps" in m.split("_")]
    estimate = None
    if with_gps and gps is not None and "gps" not in inputs.sigmas:
        inputs, estimate = _estimated_gps_sigma(inputs, params.settings, with_gps)
    out = {}
    for k, model in enumerate(fused_models(sensors)):
        rng = np.random.default_rng([int(cfg["seed"]), _STREAM["fusion"], k])
        out[model] = run_fusion(inputs, params.estimator, params.settings,
                                frozenset(model.split("_")), rng)
        if estimate is not None and model in with_gps:
            out[model].info["gps_sigma_estimate"] = estimate
        out[model].info["car_constraints"] = constraints
    return out



def _estimated_gps_sigma(inputs: Any, settings: Any, models: list[str]
                         ) -> tuple[Any, dict[str, Any]]:
    """``inputs`` with the GPS sigma that maximises the joint filter's GPS innovation
    log-likelihood (:func:`odofuse.fusion.gps_sigma.estimate_gps_sigma`; the fused model
    with the most sensors, the joint filter's settings where it is the estimator, else its
    defaults), and the record of the search."""
    from odofuse.fusion.gps_sigma import estimate_gps_sigma
    from odofuse.fusion.joint import JointParams

    joint = settings if isinstance(settings, JointParams) else JointParams()
    model = max(models, key=lambda m: len(m.split("_")))
    est = estimate_gps_sigma(inputs, joint, frozenset(model.split("_")))
    log.info("gps: sigma estimated from the innovations (%s): %.3f m", model, est.sigma_m)
    sigma = SensorSigma(est.sigma_m, None, "estimated", est.detail())
    record = {"sigma_m": est.sigma_m, "loglik": est.loglik, "model": model,
              "sigmas_m": list(est.sigmas_m), "logliks": list(est.logliks),
              "at_bound": est.at_bound, "detail": est.detail()}
    return dataclasses.replace(inputs, sigmas={**inputs.sigmas, "gps": sigma}), record


# ----------------------------------------------------------------------------- metrics
def _output_frame(dataset: Sequence) -> tuple[str, Any]:
    """The run's output frame and ``T_cam0first_level`` (:func:`register_truths`)."""
    T_cam0_imu = dataset.calib.T_cam0_imu if dataset.calib is not None else None
    return register_truths(_level_truth(dataset), dataset.ground_truth, T_cam0_imu,
                           dataset.has_cameras, ~_filled(dataset))


def _to_output(traj: Trajectory, dataset: Sequence, frame: str, T_c0f_level: Any,
               absolute: bool) -> Trajectory:
    """A track in the run's output frame (:func:`to_output_frame`)."""
    T_cam0_imu = dataset.calib.T_cam0_imu if dataset.calib is not None else None
    return to_output_frame(traj, frame, T_cam0_imu, T_c0f_level, absolute)


def metrics_step(dataset: Sequence, vo: VoTrack | None, imu: ImuTrack | None,
                 gps: GpsTrack | None, fusion: dict, calibration: Calibration,
                 cfg: Mapping[str, Any], ctx: StepContext) -> dict:
    """``metrics``: every sensor model's trajectory in the output frame, and its figures."""
    sensors = set(cfg["sensors"]["use"])
    frame, T_c0f_level = _output_frame(dataset)
    gt = dataset.ground_truth
    mp = to_params(MetricsParams, cfg["metrics"])
    filled = _filled(dataset)
    truth_filled = (mp.filled_truth == "drop" and gt is not None and filled.any()
                    and len(gt) == len(filled) and not filled.all())
    if truth_filled:
        gt = gt.slice(~filled)  # OXTS truth of records the logger filled in is made up
    singles: dict[str, Trajectory] = {}
    if "vision" in sensors and vo is not None:
        singles["vision"] = vo.trajectory
    if "imu" in sensors and imu is not None:
        singles["imu"] = imu.dead_reckoning.trajectory
    if "gps" in sensors and gps is not None:
        singles["gps"] = gps.trajectory
    tracks = {m: _to_output(t, dataset, frame, T_c0f_level, _is_absolute(m))
              for m, t in singles.items()}
    spreads = {}
    for model, res in fusion.items():
        absolute = _is_absolute(model)
        tracks[model] = _to_output(res.trajectory, dataset, frame, T_c0f_level, absolute)
        spreads[model] = np.asarray(res.spread_m)
        causal = causal_track(res)
        if causal is not None:
            tracks[model + CAUSAL] = _to_output(causal[0], dataset, frame, T_c0f_level,
                                                absolute)
            spreads[model + CAUSAL] = causal[1]
    faults = to_params(FaultParams, cfg["faults"])
    # gps.outages_s (a planned outage of the GPS model) is reported like an injected outage
    outages = tuple((float(a), float(b)) for a, b in cfg["gps.outages_s"])
    windows = dataclasses.replace(faults, gps=dataclasses.replace(
        faults.gps, outages_s=faults.gps.outages_s + outages))
    # the reference's own accuracy (OXTS pos_accuracy, where the dataset carries it)
    acc = getattr(dataset.oxts, "pos_accuracy_m", None) if dataset.oxts is not None else None
    if acc is not None and filled.any() and len(acc) == len(filled):
        acc = np.where(filled, np.nan, np.asarray(acc, dtype=float))
    if truth_filled and filled[0]:
        # a relative model starts at the first frame's truth, which is made up here: it is
        # scored from the first frame with real truth, anchored there, and written so (the
        # trajectory files are the ones scored)
        tracks = {m: t if _is_absolute(m) else anchor_at_first(t, gt) for m, t in tracks.items()}
    covariances = _output_covariances(fusion, tracks, dataset, frame, T_c0f_level,
                                      gt if truth_filled and filled[0] else None)
    models = score_models(tracks, gt, windows, float(dataset.t_s[0]),
                          truth_quality(acc) if acc is not None else {},
                          rpe_delta_frames=mp.rpe_delta_frames,
                          kitti_lengths_m=mp.kitti_lengths_m, covariances=covariances,
                          truth_orientation=_truth_orientation(dataset))
    _record_init_gps(models, imu, gps)
    if "vision" in models:
        models["vision"].update(
            vo_failed_pairs=float(vo.result.n_failed),
            vo_skipped_frames=float(np.sum(np.asarray(vo.fault_frames) == FRAME_SKIPPED)),
            vo_inliers_mean=float(np.mean(vo.result.n_inliers)),
            vo_reproj_rms_px=float(np.nanmean(vo.result.reproj_rms_px)))
    for model, res in fusion.items():
        smoothed = float(bool(res.info.get("smoothed", False)))
        models[model]["gps_rejected"] = float(res.n_gps_rejected)
        models[model]["n_smoother_passes"] = smoothed
        if model + CAUSAL in models:
            models[model + CAUSAL]["gps_rejected"] = float(res.n_gps_rejected)
            models[model + CAUSAL]["n_smoother_passes"] = 0.0
        if res.info.get("gps_loglik") is not None:
            # the (causal) filter's GPS innovation log-likelihood: compare noise settings by it
            for m in (model, model + CAUSAL):
                if m in models:
                    models[m]["gps_loglik"] = float(res.info["gps_loglik"])
    return {"frame": frame, "frame_t_s": np.asarray(dataset.t_s, dtype=float),
            "trajectories": tracks, "ground_truth": gt, "models": models,
            "geo": geo_reference(frame, T_c0f_level, dataset.gps),
            "spreads": spreads, "covariances": covariances, "faults": faults.name,
            "info": {"faults": fault_record(
                faults, len(dataset.gps) if dataset.gps is not None else 0,
                None if gps is None else gps.fixes, None if gps is None else gps.jumped,
                None if vo is None else vo.fault_frames),
                     "evaluation": _evaluation_note(dataset, gt, filled if truth_filled
                                                    else None),
                     "truth_left_out_frames": int(filled.sum()) if truth_filled else 0,
                     "gps": _gps_record(gps, calibration, fusion),
                     "imu_mounting": None if imu is None or imu.dead_reckoning.mounting is None
                     else imu.dead_reckoning.mounting.record(),
                     "imu_init": None if imu is None else {
                         "source": imu.dead_reckoning.init.source,
                         "detail": imu.dead_reckoning.init.detail,
                         "gps_used_s": float(imu.dead_reckoning.init.gps_used_s),
                         "drive_s": float(dataset.t_s[-1] - dataset.t_s[0])},
                     "platform": dataset.platform,
                     "car_constraints": next((r.info.get("car_constraints")
                                              for r in fusion.values()), None),
                     **_truth_record(dataset, gt),
                     "evo": {} if gt is None else evo_commands(
                         infer_vertical_axis(gt), mp.rpe_delta_frames,
                         _truth_orientation(dataset))},
            "sigmas": _sigmas_record(calibration, fusion),
            "calibration": {"source": calibration.source, "sequences": calibration.sequences,
                            "leakage": calibration.leakage}}


def _record_init_gps(models: dict[str, dict[str, float]], imu: ImuTrack | None,
                     gps: GpsTrack | None) -> None:
    """``models.<m>.init_gps_s``: seconds of GPS fixes each model used. A model with GPS
    in its name uses every fix (their span); one without uses only those its initial state
    was made from (the IMU's, :attr:`odofuse.core.imu.InitialState.gps_used_s`), and none
    without an IMU (vision starts at the true first pose)."""
    fixes = None if gps is None else gps.fixes
    span = float(fixes.t_s[-1] - fixes.t_s[0]) if fixes is not None and len(fixes) else 0.0
    init = float(imu.dead_reckoning.init.gps_used_s) if imu is not None else 0.0
    for model, figures in models.items():
        parts = model.removesuffix(CAUSAL).split("_")
        figures["init_gps_s"] = span if "gps" in parts else init if "imu" in parts else 0.0


def _truth_record(dataset: Sequence, gt: Trajectory | None) -> dict[str, Any]:
    """``metrics.json`` ``info.truth_has_orientation``, and ``info.truth`` saying which
    figures a truth of positions only leaves out (none where the truth has an attitude)."""
    if gt is None:
        return {}
    if _truth_orientation(dataset):
        return {"truth_has_orientation": True}
    return {"truth_has_orientation": False,
            "truth": f"{NO_ORIENTATION_TRUTH}; position figures only (ATE, 2-D and aligned "
                     "ATE, position RMS); the RPE, KITTI segment errors, drift, origin "
                     "alignment and every rotation and heading figure need the truth's "
                     "attitude and are left out"}


def _gps_estimate(fusion: dict) -> dict[str, Any] | None:
    """The record of the GPS sigma search of the fusion step (:func:`_estimated_gps_sigma`),
    or None where the GPS sigma was not estimated."""
    return next((r.info["gps_sigma_estimate"] for r in fusion.values()
                 if "gps_sigma_estimate" in r.info), None)


def _sigmas_record(calibration: Calibration, fusion: dict) -> dict[str, Any]:
    """``metrics.json`` ``sigmas``: the calibration's, and an estimated GPS sigma."""
    out = {s: dataclasses.asdict(v) for s, v in calibration.sigmas.items()}
    est = _gps_estimate(fusion)
    if est is not None:
        out["gps"] = dataclasses.asdict(SensorSigma(est["sigma_m"], None, "estimated",
                                                    est["detail"]))
    return out


def _gps_record(gps: GpsTrack | None, calibration: Calibration, fusion: dict
                ) -> dict[str, Any] | None:
    """``metrics.json`` ``info.gps``: where the fixes came from, whether the error model
    was added (``simulate``), and the filters' GPS sigma and its source: ``"covariance"``
    (the fixes' stated covariances, per fix in the joint filter; ``sigma_m`` their median),
    ``"config"`` (``gps.sigma_m``), ``"ground_truth"`` or ``"manufacturer"`` (the
    calibration's), or ``"estimated (loglik)"`` (the innovations, ``estimate``)."""
    if gps is None:
        return None
    out = dict(gps.info)
    simulate = bool(out.get("simulate", True))
    out["simulate"] = simulate
    est = _gps_estimate(fusion)
    cal = calibration.sigmas.get("gps")
    stated = out.get("sigma_source")
    if est is not None:
        out.update(sigma_source="estimated (loglik)", sigma_m=float(est["sigma_m"]),
                   estimate=est)
    elif not simulate and stated in ("covariance", "config"):
        out["sigma_m"] = float(gps.sigma_enu_m[0])
    elif cal is not None:
        out.update(sigma_source=calibration.source, sigma_m=float(cal.position_m))
    else:
        out.update(sigma_source="none", sigma_m=None)
    if simulate:
        out["simulated_sigma_m"] = float(gps.sigma_enu_m[0])
    return out


def _output_covariances(fusion: dict, tracks: Mapping[str, Trajectory], dataset: Sequence,
                        frame: str, T_c0f_level: Any, anchor_gt: Trajectory | None
                        ) -> dict[str, PositionCovariance]:
    """Each fused track's position covariance in its output frame and body point.

    The estimators state the covariance of the IMU in the level frame; the scored track is
    a fixed change of frame of it (``C' = R C R^T``), of cam0 where the output frame is
    cam0's (the lever arm adds the attitude covariance, to first order), and, for a
    relative track anchored on a pose of its own (its first, or the first with truth:
    ``anchor_gt``), relative to that pose (:func:`output_covariance`), which needs the
    cross-covariances of its errors with the anchor's (the joint filter's, with its
    smoother). Tracks without are left out: GTSAM's, and relative tracks of the
    EKF/UKF/cascade and of the joint filter without smoother.
    """
    T_cam0_imu = dataset.calib.T_cam0_imu if dataset.calib is not None else None
    out: dict[str, PositionCovariance] = {}
    for model, res in fusion.items():
        absolute = _is_absolute(model)
        causal = causal_track(res)
        for name, level, is_causal in ((model, res.trajectory, False),
                                       (model + CAUSAL, causal and causal[0], True)):
            pos, pos_att = res.covariances(causal=is_causal)
            if level is None or name not in tracks or (pos_att is None and pos is None):
                continue
            track = tracks[name]
            X = inv_T(T_cam0_imu) if track.body == "cam0" else np.eye(4)
            anchor = None
            if frame == "cam0_first" and (not absolute or T_c0f_level is None):
                anchor = 0  # anchored on its own first pose (to_output_frame)
            if anchor_gt is not None and not absolute:
                anchor = int(np.argmin(np.abs(track.t_s - anchor_gt.t_s[0])))
            cross = None if anchor is None else res.anchor_cross_covariance(anchor, is_causal)
            cov = output_covariance(level, track, X, pos_att, pos, anchor, cross)
            if cov is not None:
                out[name] = cov
    return out


def _is_absolute(model: str) -> bool:
    """A model with GPS is absolute (its own world position); the others are relative."""
    return "gps" in model.split(".")[0].split("_")


def _evaluation_note(dataset: Sequence, gt: Trajectory | None,
                     filled: np.ndarray | None = None) -> str:
    """``metrics.json`` ``info.evaluation``: what the figures were scored against."""
    if gt is None:
        return (f"no ground truth: {dataset.name} has none (e.g. KITTI odometry test "
                "sequences 11-21); trajectories are written, no figure is computed")
    note = f"scored against the ground truth of {dataset.name} ({gt.world}/{gt.body})"
    if not _truth_orientation(dataset):
        note += f" ({NO_ORIENTATION_TRUTH})"
    if filled is not None:
        note += (f"; the truth of the {int(filled.sum())} frames whose OXTS record the logger "
                 "filled in is left out")
        if filled[0]:
            note += (f", and the relative models are anchored at frame {int(np.argmin(filled))}, "
                     "the first with real truth")
    return note


# ------------------------------------------------------------------------------ report
def report_step(dataset: Sequence, metrics: dict, calibration: Calibration,
                cfg: Mapping[str, Any], ctx: StepContext) -> dict[str, bytes]:
    """``report``: the run's report files (the runner copies them into the run folder)."""
    from odofuse.report.run_report import render_report  # matplotlib: only on a cache miss

    return render_report(dataset.name, metrics, calibration.sigmas, cfg)
