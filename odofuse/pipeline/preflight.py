"""Checks made when a run starts, before any step runs: errors before work, not after it.

1. Every active step's settings are built into the library's parameter dataclasses (the
   ``params`` of each step in ``pipelines/odometry.yaml``), so ``fusion.particles=0`` or
   ``gps.sigma_m=-1`` fails before the first step, not after gps, imu and vo have run and
   been cached.
2. The folders the dataset config names must exist (a sequence or drive that is not there
   fails naming the key and listing what is there), and the sensor set is checked against
   what they hold (nothing is read): IMU/GPS on a KITTI odometry sequence without
   ``dataset.raw_root``, or vision on an OXTS-only raw drive, fail naming the key and the
   sensors.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from odofuse.errors import ConfigError, OdofuseError
from odofuse.pipeline.dag import Dag
from odofuse.pipeline.runner import select
from odofuse.pipeline.schema import to_params

__all__ = ["preflight", "validate_settings", "check_dataset"]

_NEEDS = {"vision": "images", "imu": "imu_gps", "gps": "imu_gps", "speed": "speed"}
_WHAT = {"images": "stereo images", "imu_gps": "IMU and GPS (OXTS)", "imu": "IMU samples",
         "ground_truth": "ground truth", "speed": "vehicle speed"}


def validate_settings(dag: Dag, cfg: Mapping[str, Any], steps: Iterable[str]) -> None:
    """Build every declared parameter dataclass of ``steps``; a bad value is a ConfigError.

    Raises
    ------
    ConfigError
        Naming the config key (``fusion.particles: must be >= 1, got 0``).
    """
    for name in steps:
        for key, cls in dag.steps[name].param_classes():
            try:
                if isinstance(cls, type):
                    to_params(cls, select(cfg, key))
                else:
                    cls(select(cfg, key))
            except ConfigError:
                raise
            except OdofuseError as exc:
                raise ConfigError(f"{key}: {exc}") from exc
            except (TypeError, ValueError, KeyError) as exc:
                raise ConfigError(f"{key}: invalid settings: {exc}") from exc


def check_dataset(cfg: Mapping[str, Any], sensors: Iterable[str], fused: bool) -> None:
    """Fail when the sensor set needs data the configured dataset does not have.

    Parameters
    ----------
    sensors : the run's sensor set (``sensors.use``).
    fused : whether the run fuses sensors (then ``sigma=ground_truth`` needs ground truth,
        unless ``calibration.sequences`` calibrates on other drives).
    """
    from odofuse.data.open import dataset_contents

    ds = cfg["dataset"]
    contents = dataset_contents(ds)  # also checks the keys the dataset kind needs
    sensors = list(sensors)
    label = f"sensors={cfg['sensors']['name']} ({', '.join(sensors)})"
    where = _where(ds)
    nmea = (cfg.get("gps") or {}).get("nmea_path")
    if nmea and not Path(nmea).is_file():
        raise ConfigError(f"gps.nmea_path: no NMEA log at {nmea}")
    # an NMEA log (gps.nmea_path) stands in for the dataset's GPS fixes; a dataset that
    # records an IMU without GPS (contents.imu not None: EuRoC) is asked for the IMU alone
    needs = {s: "imu" if s == "imu" and contents.imu is not None else _NEEDS[s]
             for s in sensors if s in _NEEDS and not (s == "gps" and nmea)}
    for kind in dict.fromkeys(needs.values()):
        if not getattr(contents, kind):
            users = [s for s, k in needs.items() if k == kind]
            hint = ("set dataset.raw_root to the KITTI raw root" if
                    ds["name"] == "kitti_odometry" and kind == "imu_gps" else
                    "choose a sensor set without " + "/".join(users))
            verb = "needs" if len(users) == 1 else "need"
            why = contents.missing.get(kind, "it records no vehicle speed" if kind == "speed"
                                       else "absent")
            raise ConfigError(f"{label}: {'/'.join(users)} {verb} {_WHAT[kind]}, but {where} "
                              f"has none: {why}; {hint}")
    _check_imu_start(cfg, contents, sensors, where, bool(nmea))
    others = cfg.get("calibration", {}).get("sequences") or []
    if (fused and cfg["sigma"]["source"] == "ground_truth" and not others
            and not contents.ground_truth):
        raise ConfigError(f"sigma.source=ground_truth: {label} fuses sensors with sigmas "
                          f"measured against ground truth, but {where} has none "
                          f"({contents.missing.get('ground_truth', 'absent')}); use "
                          "sigma=manufacturer or calibration.sequences=[...]")


def _check_imu_start(cfg: Mapping[str, Any], contents: Any, sensors: list[str], where: str,
                     nmea: bool) -> None:
    """The IMU's start (``imu.init_source``) needs GPS fixes or a ground truth the dataset
    has (a dataset without GPS: ``imu=truth_start``)."""
    source = (cfg.get("imu") or {}).get("init_source")
    if "imu" not in sensors:
        return
    if source == "gps" and not contents.imu_gps and not nmea:
        raise ConfigError(f"imu.init_source=gps: the IMU's initial heading and velocity come "
                          f"from GPS fixes, but {where} has none "
                          f"({contents.missing.get('imu_gps', 'absent')}); use imu=truth_start "
                          "(imu.init_source=ground_truth) or imu.init_source=rest")
    if source == "ground_truth" and not contents.ground_truth:
        raise ConfigError(f"imu.init_source=ground_truth: {where} has no ground truth "
                          f"({contents.missing.get('ground_truth', 'absent')}); use "
                          "imu.init_source=rest")


def _where(ds: Mapping[str, Any]) -> str:
    if ds["name"] == "kitti_odometry":
        from odofuse.data.open import odometry_sequence

        return f"kitti_odometry sequence {odometry_sequence(ds['sequence'])} ({ds['root']})"
    if ds["name"] == "kitti_raw":
        from odofuse.data.open import raw_drive

        date, drive = raw_drive(ds)
        return f"kitti_raw drive {date}_drive_{drive} ({ds['root']})"
    if ds["name"] == "rosbag":
        return f"rosbag {ds['path']}"
    if ds["name"] == "euroc":
        return f"euroc {ds['path']}"
    return f"dataset {ds['name']}"


def preflight(dag: Dag, cfg: Mapping[str, Any], sensors: Iterable[str],
              wanted: Iterable[str]) -> list[str]:
    """All checks of a run that will compute; returns the active steps in run order."""
    from odofuse.core.sigma import check_about, check_horizon_s
    from odofuse.data.loaders import check_selection
    from odofuse.fusion.models import SENSORS, fused_models

    sensors = list(sensors)
    bad = [s for s in sensors if s not in SENSORS]
    if bad or not sensors:
        raise ConfigError(f"sensors.use: {sensors} must be a non-empty subset of "
                          f"{', '.join(SENSORS)} (unknown: {bad})")
    if "speed" in sensors:
        if "imu" not in sensors:
            raise ConfigError(f"sensors.use: {sensors}: speed is fused with the IMU (its "
                              "forward axis); add imu")
        estimator = cfg.get("fusion", {}).get("estimator", "joint")
        if estimator != "joint":
            raise ConfigError(f"fusion.estimator={estimator}: the speed sensor is fused by the "
                              "joint estimator only; use fusion=joint or a sensor set "
                              "without speed")
    sigma_cfg = cfg.get("sigma") or {}
    check_about(sigma_cfg.get("about", "zero"))
    if check_horizon_s(sigma_cfg.get("vision_horizon_s", 0.0)) and \
            sigma_cfg.get("source", "ground_truth") != "ground_truth":
        raise ConfigError(f"sigma.vision_horizon_s: read by sigma=ground_truth only (a measured "
                          f"VO sigma); sigma={sigma_cfg.get('source')} states its figures per "
                          "frame")
    ds = cfg["dataset"]
    check_selection(ds["first"], ds["last"], ds["step"])
    active = dag.active(sensors, wanted)
    validate_settings(dag, cfg, active)
    fused = bool(fused_models(sensors))
    check_dataset(cfg, sensors, fused=fused)
    _check_variants(dag, cfg, active, sensors, fused)
    return active


def _check_variants(dag: Dag, cfg: Mapping[str, Any], active: Iterable[str],
                    sensors: list[str], fused: bool) -> None:
    """The other drives of each active step's declared variant inputs (the drives of
    ``calibration.sequences``): their configs can be made and their data are there
    (:func:`check_dataset`, ``fused`` as for the run's own drive)."""
    from odofuse.pipeline.dag import import_target

    for step in active:
        for var in dag.steps[step].variants:
            make = import_target(var.config, f"variants.{var.name}")
            for name in select(cfg, var.over) or ():
                check_dataset(make(cfg, str(name)), sensors, fused=fused)
