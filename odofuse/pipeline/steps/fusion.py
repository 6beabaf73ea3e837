"""The ``fusion`` step: one estimate per fused sensor model."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np

from odofuse.core.imu import ImuParams
from odofuse.core.model_name import ModelName
from odofuse.core.sigma import (
    SensorSigma,
)
from odofuse.data.sequence import Sequence
from odofuse.errors import MissingDataError
from odofuse.fusion.models import fused_models
from odofuse.pipeline.artefacts import Calibration, GpsTrack, ImuTrack, VoTrack
from odofuse.pipeline.fusion_params import (
    fusion_params,
    imu_grade_settings,
    imu_record_settings,
    platform_settings,
)
from odofuse.pipeline.runner import StepContext
from odofuse.pipeline.steps._common import STREAM, log

__all__ = ["fusion_inputs", "fusion_step"]


def fusion_inputs(dataset: Sequence, vo: VoTrack | None, imu: ImuTrack | None,
                   gps: GpsTrack | None, calibration: Calibration,
                   use_speed: bool = False, fuses_gps: bool = True) -> Any:
    """The estimators' inputs; ``fuses_gps``: for a model that fuses GPS (its initial state
    and IMU track may use every fix, :meth:`ImuTrack.for_model`; its causal track starts
    from IMU alone's, ``FusionInputs.init_causal``, decision 0033) or for one without."""
    from odofuse.core.imu import initial_fixes, initial_state
    from odofuse.fusion.inputs import FusionInputs

    dr = imu.for_model(fuses_gps) if imu is not None else None
    init_causal = None
    if dr is not None:
        init = dr.init
        if fuses_gps:
            assert imu is not None  # dr is IMU's
            init_causal = imu.init_causal or imu.dead_reckoning.init
    else:
        samples, params = dataset.require_imu(), ImuParams()
        init = initial_state(samples, params.for_gps_models(), gps=gps.fixes)
        init_causal = initial_state(samples, params, gps=initial_fixes(
            samples, gps.fixes, params.align_window_s))
    T_cam0_imu = dataset.calib.T_cam0_imu if dataset.calib is not None else None
    return FusionInputs(
        t_s=dataset.t_s, init=init, sigmas=dict(calibration.sigmas),
        imu=imu.samples if imu is not None else None,
        imu_track=dr.trajectory if dr is not None else None,
        vo_T_prev_curr=vo.result.T_prev_curr if vo is not None else None,
        vo_failed=vo.result.failed if vo is not None else None,
        vo_cov_prev_curr=vo.result.cov_prev_curr if vo is not None else None,
        T_cam0_imu=T_cam0_imu, gps=gps.fixes if gps is not None else None,
        imu_filled=imu.filled if imu is not None else None,
        speed=dataset.speed if use_speed else None,
        imu_bias=dr.bias() if dr is not None else None, init_causal=init_causal)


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
    params, gyro_prior = imu_grade_settings(params, dataset.imu_grade)
    params, gyro_model = imu_record_settings(params, dataset.imu_rates,
                                             dataset.imu_gyro_noise_density_radps_per_sqrt_hz)
    sensors = list(cfg["sensors"]["use"])
    models = fused_models(sensors)
    if not models:
        return {}  # one sensor: nothing to fuse
    if "speed" in sensors and dataset.speed is None:
        raise MissingDataError(f"{dataset.name}: sensors.use has speed, but the dataset has "
                               "no vehicle-speed records")
    inputs = {fuses: fusion_inputs(dataset, vo, imu, gps, calibration, "speed" in sensors,
                                   fuses) for fuses in {m.uses("gps") for m in models}}
    with_gps = [m for m in models if m.uses("gps")]
    estimate = None
    if with_gps and gps is not None and "gps" not in inputs[True].sigmas:
        inputs[True], estimate = _estimated_gps_sigma(inputs[True], params.settings, with_gps)
    out = {}
    for k, model in enumerate(models):
        rng = np.random.default_rng([int(cfg["seed"]), STREAM["fusion"], k])
        model_inputs = inputs[model.uses("gps")]
        settings, pos_rw = _model_settings(model_inputs, params.settings, model)
        res = run_fusion(model_inputs, params.estimator, settings, frozenset(model.sensors),
                         rng)
        if estimate is not None and model.uses("gps"):
            res.info["gps_sigma_estimate"] = estimate
        if pos_rw is not None:
            res.info["pos_rw_estimate"] = pos_rw
        res.info["car_constraints"] = constraints
        if model.uses("vision") and model.uses("imu"):
            res.info["gyro_yaw_bias_prior"] = gyro_prior
            res.info["gyro_with_vo"] = gyro_model
        out[str(model)] = res
    return out


def _model_settings(inputs: Any, settings: Any, model: ModelName
                    ) -> tuple[Any, dict[str, Any] | None]:
    """The estimator's settings for ``model``: the joint filter's with the position random
    walk of the model's own GPS innovations where ``fusion.joint.motion.estimate_pos_rw``
    asks for it and the model fuses GPS (:func:`odofuse.fusion.pos_rw.estimate_pos_rw`),
    with the record of the search; else ``settings`` as they are and None."""
    from odofuse.fusion.joint import JointParams

    if not (isinstance(settings, JointParams) and settings.motion.estimate_pos_rw
            and model.uses("gps")):
        return settings, None
    from odofuse.fusion.pos_rw import estimate_pos_rw, with_pos_rw

    est = estimate_pos_rw(inputs, settings, frozenset(model.sensors))
    log.info("%s: position random walk from the GPS innovations: %.4f m/sqrt(s)%s", model,
             est.pos_rw_m_per_sqrt_s, " (at the search's bound)" if est.at_bound else "")
    return with_pos_rw(settings, est.pos_rw_m_per_sqrt_s), est.record()


def _estimated_gps_sigma(inputs: Any, settings: Any, models: list[ModelName]
                         ) -> tuple[Any, dict[str, Any]]:
    """``inputs`` with the GPS sigma that maximises the joint filter's GPS innovation
    log-likelihood (:func:`odofuse.fusion.gps_sigma.estimate_gps_sigma`; the fused model
    with the most sensors, the joint filter's settings where it is the estimator, else its
    defaults), and the record of the search."""
    from odofuse.fusion.gps_sigma import estimate_gps_sigma
    from odofuse.fusion.joint import JointParams

    joint = settings if isinstance(settings, JointParams) else JointParams()
    model = max(models, key=lambda m: len(m.sensors))
    est = estimate_gps_sigma(inputs, joint, frozenset(model.sensors))
    log.info("gps: sigma estimated from the innovations (%s): %.3f m", model, est.sigma_m)
    sigma = SensorSigma(est.sigma_m, None, "estimated", est.detail())
    record = {"sigma_m": est.sigma_m, "loglik": est.loglik, "model": str(model),
              "sigmas_m": list(est.sigmas_m), "logliks": list(est.logliks),
              "at_bound": est.at_bound, "detail": est.detail()}
    return dataclasses.replace(inputs, sigmas={**inputs.sigmas, "gps": sigma}), record
