"""odofuse.fusion: estimators fusing IMU, stereo VO and GPS in the level (ENU) frame.

``run_fusion(inputs, estimator, params, sensors, rng)`` dispatches on the estimator name:

- ``"joint"`` (default): odofuse's error-state Kalman filter (:mod:`.joint`);
- ``"cascade"``: the thesis's cascaded particle filters (:mod:`.cascade`);
- ``"ekf"``, ``"ukf"``: filterpy peers; ``"gtsam"``: optional factor graph (:mod:`.peers`).
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Callable, Mapping
from typing import Any, NamedTuple

import numpy as np

from odofuse.errors import ConfigError
from odofuse.fusion.cascade import CascadeParams, Stage, run_cascade
from odofuse.fusion.inputs import FusionInputs, align_gps
from odofuse.fusion.joint import JointParams, run_joint
from odofuse.fusion.peers import GtsamParams, PeerParams, run_ekf, run_gtsam, run_ukf
from odofuse.fusion.pf import ParticleFilter
from odofuse.fusion.result import FusionResult

__all__ = [
    "ESTIMATORS",
    "Estimator",
    "DEFAULT_ESTIMATOR",
    "run_fusion",
    "make_params",
    "FusionInputs",
    "FusionResult",
    "align_gps",
    "CascadeParams",
    "Stage",
    "run_cascade",
    "JointParams",
    "run_joint",
    "PeerParams",
    "GtsamParams",
    "run_ekf",
    "run_ukf",
    "run_gtsam",
    "ParticleFilter",
]

DEFAULT_ESTIMATOR = "joint"

class Estimator(NamedTuple):
    """One entry of the estimator registry.

    ``params``: its settings dataclass; ``run``: ``(inputs, params, sensors, rng) ->
    FusionResult``; ``node``: the config key of its settings (``fusion.<node>.*``; the EKF
    and UKF share ``peer``); ``stochastic``: whether it draws random numbers (only then
    does the seed enter its cache key).
    """

    params: type
    run: Callable[..., FusionResult]
    node: str
    stochastic: bool = False


ESTIMATORS: dict[str, Estimator] = {
    "joint": Estimator(JointParams, run_joint, "joint"),
    "cascade": Estimator(CascadeParams, run_cascade, "cascade", stochastic=True),
    "ekf": Estimator(PeerParams, run_ekf, "peer"),
    "ukf": Estimator(PeerParams, run_ukf, "peer"),
    "gtsam": Estimator(GtsamParams, run_gtsam, "gtsam"),
}
"""The estimator registry: name -> :class:`Estimator` (the one list of estimators)."""


def make_params(estimator: str, params: Mapping[str, Any] | Any | None) -> Any:
    """The estimator's params dataclass from a mapping (unknown key -> :class:`ConfigError`).

    An instance of the right dataclass is passed through unchanged.
    """
    if estimator not in ESTIMATORS:
        raise ConfigError(f"fusion.estimator: unknown {estimator!r}; choose one of "
                          f"{sorted(ESTIMATORS)}")
    cls = ESTIMATORS[estimator].params
    if params is None:
        return cls()
    if isinstance(params, cls):
        return params
    if not isinstance(params, Mapping):
        raise ConfigError(f"fusion.params: expected a mapping for {estimator!r}, got "
                          f"{type(params).__name__}")
    return _from_mapping(cls, params, f"fusion.{estimator}")


def _from_mapping(cls: type, params: Mapping[str, Any], prefix: str) -> Any:
    """``cls`` from a mapping whose keys are checked against its fields (``prefix``: the
    config key named in errors); a mapping given for a dataclass-typed field builds that
    part the same way (``{"nhc": {"enabled": False}}``)."""
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    for key in params:
        if key not in names:
            raise ConfigError(f"{prefix}.{key}: unknown key; known: {sorted(names)}")
    values = dict(params)
    for key, value in values.items():
        if isinstance(value, Mapping) and dataclasses.is_dataclass(hints[key]):
            values[key] = _from_mapping(hints[key], value, f"{prefix}.{key}")
        elif isinstance(value, list):
            values[key] = tuple(value)
    try:
        return cls(**values)
    except TypeError as exc:
        raise ConfigError(f"{prefix}: {exc}") from exc


def run_fusion(
    inputs: FusionInputs,
    estimator: str = DEFAULT_ESTIMATOR,
    params: Mapping[str, Any] | Any | None = None,
    sensors: frozenset[str] | set[str] | None = None,
    rng: np.random.Generator | None = None,
) -> FusionResult:
    """Run ``estimator`` on ``inputs`` with the given sensor subset.

    Parameters
    ----------
    inputs : estimator inputs. estimator : one of :data:`ESTIMATORS`.
    params : that estimator's settings (mapping or its params dataclass; None: defaults).
    sensors : subset of {"imu", "vision", "gps", "speed"}; None uses every sensor present
        (``speed``: the joint estimator only, with ``imu``).
    rng : random generator (needed by "cascade"; the Kalman filters are deterministic).

    Raises
    ------
    ConfigError : unknown estimator, unknown parameter key or sensor name.
    """
    prm = make_params(estimator, params)
    if sensors is not None:
        sensors = frozenset(sensors)
        bad = sensors - {"imu", "vision", "gps", "speed"}
        if bad:
            raise ConfigError(f"fusion.sensors: unknown {sorted(bad)}; use imu, vision, gps, "
                              "speed")
        if "speed" in sensors and estimator != "joint":
            raise ConfigError(f"fusion.estimator={estimator}: the speed sensor is fused by the "
                              "joint estimator only; use fusion=joint or a sensor set without "
                              "speed")
    return ESTIMATORS[estimator].run(inputs, prm, sensors, rng)
