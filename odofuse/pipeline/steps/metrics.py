"""The ``metrics`` step: every model's track in the output frame, scored against the truth."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from odofuse.core.consistency import PositionCovariance, output_covariance
from odofuse.core.faults import (
    FaultParams,
    fault_record,
)
from odofuse.core.frames import geo_reference
from odofuse.core.geometry import inv_T
from odofuse.core.metrics import anchor_at_first, infer_vertical_axis
from odofuse.core.model_name import ModelName
from odofuse.core.scoring import (
    evo_commands,
    fusion_figures,
    init_gps_figures,
    merge_records,
    score_models,
)
from odofuse.core.sigma import (
    SensorSigma,
)
from odofuse.core.standard_metrics import MetricsParams, truth_quality
from odofuse.core.types import Trajectory
from odofuse.data.sequence import Sequence
from odofuse.fusion.models import causal_track
from odofuse.pipeline.artefacts import Calibration, GpsTrack, ImuTrack, VoTrack
from odofuse.pipeline.runner import StepContext
from odofuse.pipeline.schema import to_params
from odofuse.pipeline.steps._common import (
    FRAME_SKIPPED,
    NO_ORIENTATION_TRUTH,
    filled_records,
    output_frame,
    to_output,
    truth_has_orientation,
)

__all__ = ["metrics_step"]


def metrics_step(dataset: Sequence, vo: VoTrack | None, imu: ImuTrack | None,
                 gps: GpsTrack | None, fusion: dict, calibration: Calibration,
                 cfg: Mapping[str, Any], ctx: StepContext) -> dict:
    """``metrics``: every sensor model's trajectory in the output frame, and its figures."""
    sensors = set(cfg["sensors"]["use"])
    frame, T_c0f_level = output_frame(dataset)
    gt = dataset.ground_truth
    mp = to_params(MetricsParams, cfg["metrics"])
    filled = filled_records(dataset)
    truth_filled = (mp.filled_truth == "drop" and gt is not None and filled.any()
                    and len(gt) == len(filled) and not filled.all())
    if truth_filled:
        gt = gt.slice(~filled)  # OXTS truth of records the logger filled in is made up
    singles: dict[ModelName, Trajectory] = {}
    if "vision" in sensors and vo is not None:
        singles[ModelName(("vision",))] = vo.trajectory
    if "imu" in sensors and imu is not None:
        singles[ModelName(("imu",))] = imu.dead_reckoning.trajectory
    if "gps" in sensors and gps is not None:
        singles[ModelName(("gps",))] = gps.trajectory
    tracks = {n: to_output(t, dataset, frame, T_c0f_level, n.absolute)
              for n, t in singles.items()}
    spreads: dict[ModelName, np.ndarray] = {}
    for model, res in fusion.items():
        name = ModelName.parse(model)  # the fusion artefact keys its results by their text
        tracks[name] = to_output(res.trajectory, dataset, frame, T_c0f_level, name.absolute)
        spreads[name] = np.asarray(res.spread_m)
        causal = causal_track(res)
        if causal is not None:
            tracks[name.causal_track()] = to_output(causal[0], dataset, frame, T_c0f_level,
                                                     name.absolute)
            spreads[name.causal_track()] = causal[1]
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
        tracks = {n: t if n.absolute else anchor_at_first(t, gt) for n, t in tracks.items()}
    covariances = _output_covariances(fusion, tracks, dataset, frame, T_c0f_level,
                                      gt if truth_filled and filled[0] else None)
    scores = score_models(tracks, gt, windows, float(dataset.t_s[0]),
                          truth_quality(acc) if acc is not None else {},
                          rpe_delta_frames=mp.rpe_delta_frames,
                          kitti_lengths_m=mp.kitti_lengths_m, covariances=covariances,
                          truth_orientation=truth_has_orientation(dataset),
                          records=_records(list(tracks), vo, imu, gps, fusion))
    models = scores.as_dict()
    return {"frame": frame, "frame_t_s": np.asarray(dataset.t_s, dtype=float),
            "trajectories": _by_text(tracks), "ground_truth": gt, "models": models,
            "geo": geo_reference(frame, T_c0f_level, dataset.gps),
            "spreads": _by_text(spreads), "covariances": _by_text(covariances),
            "faults": faults.name,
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
                     "imu_bias": None if imu is None else _bias_record(imu.dead_reckoning),
                     "platform": dataset.platform,
                     "car_constraints": next((r.info.get("car_constraints")
                                              for r in fusion.values()), None),
                     "imu_grade": dataset.imu_grade,
                     "gyro_yaw_bias_prior": next((r.info["gyro_yaw_bias_prior"]
                                                  for r in fusion.values()
                                                  if "gyro_yaw_bias_prior" in r.info), None),
                     "imu_rates": dataset.imu_rates,
                     "gyro_with_vo": next((r.info["gyro_with_vo"] for r in fusion.values()
                                           if "gyro_with_vo" in r.info), None),
                     **_truth_record(dataset, gt),
                     "evo": {} if gt is None else evo_commands(
                         infer_vertical_axis(gt), mp.rpe_delta_frames,
                         truth_has_orientation(dataset))},
            "sigmas": _sigmas_record(calibration, fusion),
            "calibration": {"source": calibration.source, "sequences": calibration.sequences,
                            "leakage": calibration.leakage}}


def _by_text(by_name: Mapping[ModelName, Any]) -> dict[str, Any]:
    """A per-model mapping keyed by the models' text (the artefact's and the files' names)."""
    return {str(n): v for n, v in by_name.items()}


def _records(names: list[ModelName], vo: VoTrack | None, imu: ImuTrack | None,
             gps: GpsTrack | None, fusion: dict) -> dict[ModelName, dict[str, float]]:
    """The figures each model's steps recorded (no truth in them): the seconds of GPS each
    used (``init_gps_s``: the IMU's initial state's, :attr:`odofuse.core.imu.InitialState
    .gps_used_s`, for a model without GPS), the VO's statistics, the fused estimators'
    records (:func:`~odofuse.core.scoring.fusion_figures`) and, for the causal track of a
    model with GPS, the seconds of fixes its initial state was made from
    (``init_state_gps_s``)."""
    fixes = None if gps is None else gps.fixes
    span = float(fixes.t_s[-1] - fixes.t_s[0]) if fixes is not None and len(fixes) else 0.0
    init = float(imu.dead_reckoning.init.gps_used_s) if imu is not None else 0.0
    vision: dict[ModelName, dict[str, float]] = {}
    if vo is not None:
        vision[ModelName(("vision",))] = {
            "vo_failed_pairs": float(vo.result.n_failed),
            "vo_skipped_frames": float(np.sum(np.asarray(vo.fault_frames) == FRAME_SKIPPED)),
            "vo_inliers_mean": float(np.mean(vo.result.n_inliers)),
            "vo_reproj_rms_px": float(np.nanmean(vo.result.reproj_rms_px))}
    fused = [fusion_figures(ModelName.parse(model), res.n_gps_rejected,
                            bool(res.info.get("smoothed", False)), res.info.get("gps_loglik"),
                            (res.info.get("pos_rw_estimate") or {}).get("pos_rw_m_per_sqrt_s"))
             for model, res in fusion.items()]
    # the causal track of a model with GPS starts from a state made from the first fixes
    # alone: what it saw of fixes later than its frame (decision 0033)
    starts = {ModelName.parse(model).causal_track():
              {"init_state_gps_s": float(res.info["causal_init"]["gps_used_s"])}
              for model, res in fusion.items() if "causal_init" in res.info}
    return merge_records(init_gps_figures(names, span, init), vision, *fused, starts)


def _truth_record(dataset: Sequence, gt: Trajectory | None) -> dict[str, Any]:
    """``metrics.json`` ``info.truth_has_orientation``, and ``info.truth`` saying which
    figures a truth of positions only leaves out (none where the truth has an attitude)."""
    if gt is None:
        return {}
    if truth_has_orientation(dataset):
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


def _output_covariances(fusion: dict, tracks: Mapping[ModelName, Trajectory],
                        dataset: Sequence, frame: str, T_c0f_level: Any,
                        anchor_gt: Trajectory | None) -> dict[ModelName, PositionCovariance]:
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
    out: dict[ModelName, PositionCovariance] = {}
    for model, res in fusion.items():
        absolute = ModelName.parse(model).absolute
        causal = causal_track(res)
        for name, level, is_causal in ((ModelName.parse(model), res.trajectory, False),
                                       (ModelName.parse(model).causal_track(),
                                        causal and causal[0], True)):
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
            anchor_cov = None if anchor is None else res.anchor_covariance(anchor, is_causal)
            cov = output_covariance(level, track, X, pos_att, pos, anchor, cross, anchor_cov)
            if cov is not None:
                out[name] = cov
    return out


def _evaluation_note(dataset: Sequence, gt: Trajectory | None,
                     filled: np.ndarray | None = None) -> str:
    """``metrics.json`` ``info.evaluation``: what the figures were scored against."""
    if gt is None:
        return (f"no ground truth: {dataset.name} has none (e.g. KITTI odometry test "
                "sequences 11-21); trajectories are written, no figure is computed")
    note = f"scored against the ground truth of {dataset.name} ({gt.world}/{gt.body})"
    if not truth_has_orientation(dataset):
        note += f" ({NO_ORIENTATION_TRUTH})"
    if filled is not None:
        note += (f"; the truth of the {int(filled.sum())} frames whose OXTS record the logger "
                 "filled in is left out")
        if filled[0]:
            note += (f", and the relative models are anchored at frame {int(np.argmin(filled))}, "
                     "the first with real truth")
    return note


def _bias_record(dr: Any) -> dict[str, Any]:
    """The biases IMU alone subtracted (and the fused models start from), and how."""
    return {"accel_mps2": [float(x) for x in dr.accel_bias_mps2],
            "gyro_radps": [float(x) for x in dr.gyro_bias_radps],
            "rest_s": float(dr.bias_rest_s), "sigma_accel_mps2": float(dr.bias_sigma[0]),
            "sigma_gyro_radps": float(dr.bias_sigma[1]), "detail": dr.bias_detail}
