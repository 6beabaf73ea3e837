"""The ``fusion`` config group: one schema per estimator, built from the registry.

``conf/fusion/<name>.yaml`` selects the schema ``schema_<name>`` (Hydra's structured config
per group option), which holds ``estimator: <name>``, that estimator's settings under
``fusion.<node>`` (:data:`odofuse.fusion.ESTIMATORS`: ``fusion.joint.*``,
``fusion.cascade.*``, ``fusion.peer.*`` for the EKF/UKF, ``fusion.gtsam.*``), and the
particle-filter shortcuts ``fusion.particles``, ``fusion.resampling`` and
``fusion.ess_threshold``: they set every cascade stage, and every option accepts them so
that a sweep over estimators and particle counts (``experiment=ablation``) composes; the
estimators that draw no particles ignore them.

:func:`fusion_key_config` is the fusion step's cache-key config: the chosen estimator's
effective settings only, and the seed only for an estimator that draws random numbers, so
jobs that differ in settings their estimator ignores share one cache entry.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field, make_dataclass
from typing import Any, Optional

from odofuse.errors import ConfigError
from odofuse.fusion import ESTIMATORS
from odofuse.fusion.cascade import CascadeParams
from odofuse.fusion.joint import JointParams
from odofuse.pipeline.schema import schema_of, to_params

__all__ = ["FusionParams", "fusion_params", "fusion_schemas", "fusion_key_config",
           "imu_grade_settings", "imu_record_settings", "platform_settings", "SHORTCUTS"]

SHORTCUTS = ("particles", "resampling", "ess_threshold")
"""Keys every fusion option accepts; only the cascade (particle filters) reads them."""


@dataclass(frozen=True)
class FusionParams:
    """The chosen estimator and its settings (the cascade's with the shortcuts applied)."""

    estimator: str
    settings: Any


def fusion_schemas() -> dict[str, type]:
    """``{"schema_<name>": dataclass}`` for every registered estimator (ConfigStore nodes)."""
    out = {}
    for name, est in ESTIMATORS.items():
        out[f"schema_{name}"] = make_dataclass(f"{name.capitalize()}FusionConf", [
            ("estimator", str, field(default=name)),
            ("particles", Optional[int], field(default=None)),  # noqa: UP045
            ("resampling", Optional[str], field(default=None)),  # noqa: UP045
            ("ess_threshold", Optional[float], field(default=None)),  # noqa: UP045
            (est.node, schema_of(est.params), field(default_factory=schema_of(est.params))),
        ])
    return out


def _cascade_with_shortcuts(c: CascadeParams, node: Mapping[str, Any]) -> CascadeParams:
    changes: dict[str, Any] = {}
    if node.get("particles") is not None:
        n = int(node["particles"])
        changes["position_stages"] = tuple(
            dataclasses.replace(s, particles=n) for s in c.position_stages)
        changes["orientation_stages"] = tuple(
            dataclasses.replace(s, particles=n) for s in c.orientation_stages)
    if node.get("resampling") is not None:
        changes["resampling"] = node["resampling"]
    if node.get("ess_threshold") is not None:
        changes["ess_threshold"] = float(node["ess_threshold"])
    return dataclasses.replace(c, **changes) if changes else c


def fusion_params(node: Mapping[str, Any]) -> FusionParams:
    """Validate a composed ``fusion`` node into :class:`FusionParams`.

    Raises
    ------
    ConfigError
        Unknown estimator, ``fusion.particles < 1``, or a bad setting (naming the key).
    """
    name = node.get("estimator")
    if name not in ESTIMATORS:
        raise ConfigError(f"fusion.estimator: {name!r} is not one of {', '.join(ESTIMATORS)}")
    if node.get("particles") is not None and int(node["particles"]) < 1:
        raise ConfigError(f"fusion.particles: must be >= 1, got {node['particles']}")
    est = ESTIMATORS[name]
    settings = to_params(est.params, node.get(est.node) or {})
    if est.params is CascadeParams:
        settings = _cascade_with_shortcuts(settings, node)
    return FusionParams(name, settings)


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    if isinstance(value, frozenset):
        return sorted(_plain(v) for v in value)
    return value


def fusion_key_config(sub: Mapping[str, Any]) -> dict[str, Any]:
    """The fusion step's key config: ``{"fusion": {estimator, settings}, "sensors", "seed"}``
    with the effective settings of the chosen estimator only, and ``seed`` None for an
    estimator that draws no random numbers."""
    params = fusion_params(sub["fusion"])
    stochastic = ESTIMATORS[params.estimator].stochastic
    return {"fusion": {"estimator": params.estimator, "settings": _plain(params.settings)},
            "sensors": sub["sensors"], "seed": sub["seed"] if stochastic else None}


def platform_settings(params: FusionParams, platform: str
                      ) -> tuple[FusionParams, dict[str, Any]]:
    """The fusion settings for the dataset's platform (``Sequence.platform``), and the
    record of the car-only constraints used. A car keeps the settings as configured; on
    another platform (EuRoC's MAV) the joint filter's non-holonomic constraint,
    zero-velocity updates and mounting angles (observed only through the non-holonomic
    constraint) are off. The other estimators apply no vehicle constraint."""
    s = params.settings
    if not isinstance(s, JointParams):
        return params, {"platform": platform, "nhc": False, "zupt": False,
                        "mounting_angles": False}
    if platform != "car":
        s = dataclasses.replace(
            s, nhc=dataclasses.replace(s.nhc, enabled=False, init_mount_pitch_sigma_rad=0.0,
                                       init_mount_yaw_sigma_rad=0.0),
            zupt=dataclasses.replace(s.zupt, enabled=False))
        params = dataclasses.replace(params, settings=s)
    return params, {"platform": platform, "nhc": s.nhc.enabled, "zupt": s.zupt.enabled,
                    "mounting_angles": bool(s.nhc.init_mount_pitch_sigma_rad > 0
                                            or s.nhc.init_mount_yaw_sigma_rad > 0)}


def imu_grade_settings(params: FusionParams, imu_grade: str | None
                       ) -> tuple[FusionParams, dict[str, Any]]:
    """The fusion settings for the dataset's IMU (``Sequence.imu_grade``), and the record of
    the gyro's yaw bias prior with VO. Where ``fusion.joint.vo.init_gyro_yaw_bias_sigma_radps``
    is None, the joint filter takes the grade's bias std
    (:func:`odofuse.fusion.joint.prior.with_imu_grade`); without a grade it stays
    None (the filter's horizontal figure, ``vo.init_gyro_bias_sigma_radps``). A figure the
    run sets is kept. The other estimators have no such prior."""
    from odofuse.fusion.joint.prior import with_imu_grade

    s = params.settings
    if not isinstance(s, JointParams):
        return params, {"imu_grade": imu_grade, "gyro_yaw_bias_sigma_radps": None}
    if s.vo.gyro_priors == "imu":
        return params, {"imu_grade": imu_grade,
                        "gyro_yaw_bias_sigma_radps": s.imu.init_gyro_bias_sigma_radps,
                        "source": "fusion.joint.imu (fusion.joint.vo.gyro_priors=imu)"}
    source = "fusion.joint.vo.init_gyro_yaw_bias_sigma_radps"
    if s.vo.init_gyro_yaw_bias_sigma_radps is None and imu_grade is not None:
        s, source = with_imu_grade(s, imu_grade), f"IMU grade {imu_grade}"
        params = dataclasses.replace(params, settings=s)
    yaw = s.vo.init_gyro_yaw_bias_sigma_radps
    if yaw is None:
        yaw, source = s.vo.init_gyro_bias_sigma_radps, "fusion.joint.vo.init_gyro_bias_sigma_radps"
    return params, {"imu_grade": imu_grade, "gyro_yaw_bias_sigma_radps": float(yaw),
                    "source": source}


def imu_record_settings(params: FusionParams, rates: str | None,
                        gyro_density_radps_per_sqrt_hz: float | None
                        ) -> tuple[FusionParams, dict[str, Any] | None]:
    """The joint filter's gyro model with VO for the dataset's records (``Sequence.imu_rates``,
    ``Sequence.imu_gyro_noise_density_radps_per_sqrt_hz``;
    :func:`odofuse.fusion.joint.prior.with_imu_records`, decision 0035), and its record:
    the end-sample weight and noise density the filter takes with VO and where each came
    from. The other estimators have no such model (None)."""
    from odofuse.fusion.joint.prior import (
        vo_gyro_end_weight,
        vo_gyro_noise_density,
        with_gyro_priors,
        with_imu_records,
    )

    s = params.settings
    if not isinstance(s, JointParams):
        return params, None
    key = "fusion.joint.vo."
    w_from = (key + "gyro_end_weight" if s.vo.gyro_end_weight is not None
              else f"imu_rates {rates}" if rates is not None else "the filter's default")
    d_from = (key + "gyro_noise_density_radps_per_sqrt_hz"
              if s.vo.gyro_noise_density_radps_per_sqrt_hz is not None
              else "the dataset's gyro records" if gyro_density_radps_per_sqrt_hz is not None
              else "the filter's default (KITTI's synced OXTS)")
    s = with_imu_records(s, rates, gyro_density_radps_per_sqrt_hz)
    density = vo_gyro_noise_density(with_gyro_priors(s))  # the density the filter takes
    if s.vo.gyro_priors == "imu":
        d_from = "fusion.joint.imu (fusion.joint.vo.gyro_priors=imu)"
    return dataclasses.replace(params, settings=s), {
        "imu_rates": rates, "gyro_end_weight": vo_gyro_end_weight(s), "end_weight_source": w_from,
        "gyro_noise_density_radps_per_sqrt_hz": density, "noise_density_source": d_from}
