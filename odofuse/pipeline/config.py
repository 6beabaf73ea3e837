"""The top-level config schema (``base_config``) and its registration in the ConfigStore.

Group schemas are derived from the library's own parameter dataclasses
(:func:`odofuse.pipeline.schema.schema_of`), so there is one definition of each parameter.
"""

from __future__ import annotations

from dataclasses import dataclass, field, make_dataclass
from typing import Any, List, Optional  # noqa: UP035

from hydra.core.config_store import ConfigStore

from odofuse.pipeline.schema import (
    CacheConf,
    EvalConf,
    ExperimentConf,
    PathsConf,
    ReportConf,
    RuntimeConf,
    SensorsConf,
    schema_of,
)

__all__ = ["register_configs", "DATASET_KINDS"]

DATASET_KINDS = ("synthetic", "kitti_odometry", "kitti_raw", "rosbag", "euroc")


@dataclass
class SigmaConf:
    """Where sensor sigmas come from; datasheet figures for ``source=manufacturer``.

    Each ``*_m`` figure is quoted in ``*_unit`` (a Table 3 measure) and converted to a
    per-axis RMS sigma; orientation figures are per-step standard deviations (rad).
    ``about`` (``source=ground_truth``): a measured error's spread is taken about ``zero``
    (its RMS, the default) or about its ``mean`` (the thesis's std;
    :data:`odofuse.core.sigma.ABOUT`). ``vision_horizon_s`` (``source=ground_truth``): VO's
    increments are taken over this many seconds, so that its per-frame sigma is the white
    noise that grows as VO's error does over that time (0: one frame, the thesis's;
    :func:`odofuse.core.sigma.sigma_from_ground_truth`, decision 0030).
    """

    source: str = "ground_truth"
    about: str = "zero"
    vision_horizon_s: float = 0.0
    vision_position_m: float = 0.05
    vision_position_unit: str = "RMS"
    vision_orientation_rad: float = 0.002
    imu_position_m: float = 0.05
    imu_position_unit: str = "RMS"
    imu_orientation_rad: float = 0.0005


@dataclass
class BagTopicsConf:
    """``dataset.topics`` of ``dataset=rosbag`` (None or a topic the bag lacks: absent)."""

    left: Optional[str] = None  # noqa: UP045
    right: Optional[str] = None  # noqa: UP045
    left_info: Optional[str] = None  # noqa: UP045
    right_info: Optional[str] = None  # noqa: UP045
    imu: Optional[str] = None  # noqa: UP045
    gnss: Optional[str] = None  # noqa: UP045
    speed: Optional[str] = None  # noqa: UP045
    truth: Optional[str] = None  # noqa: UP045


@dataclass
class KalibrConf:
    """``dataset.kalibr``: Kalibr files used where a bag has no CameraInfo/``/tf_static``."""

    camchain: Optional[str] = None  # noqa: UP045
    imu: Optional[str] = None  # noqa: UP045


@dataclass
class CalibrationConf:
    """``sequences``: calibrate sigmas on these drives instead of the evaluated one."""

    sequences: List[str] = field(default_factory=list)  # noqa: UP006


def _build_base() -> type:
    from odofuse.core.faults import FaultParams
    from odofuse.core.gnss import GpsParams
    from odofuse.core.imu import ImuParams
    from odofuse.core.standard_metrics import MetricsParams
    from odofuse.pipeline.vision_params import vo_schema
    from odofuse.sim.params import SyntheticParams

    dataset = make_dataclass("DatasetConf", [
        ("name", str, field(default="synthetic")),
        ("root", Optional[str], field(default=None)),  # noqa: UP045
        ("sequence", Optional[str], field(default=None)),  # noqa: UP045
        ("date", Optional[str], field(default=None)),  # noqa: UP045
        ("drive", Optional[str], field(default=None)),  # noqa: UP045
        ("raw_root", Optional[str], field(default=None)),  # noqa: UP045
        ("path", Optional[str], field(default=None)),  # noqa: UP045 - rosbag, euroc
        ("topics", BagTopicsConf, field(default_factory=BagTopicsConf)),
        ("kalibr", KalibrConf, field(default_factory=KalibrConf)),
        ("on_bad_sample", str, field(default="error")),  # dataset=rosbag: error | skip
        ("first", int, field(default=0)),
        ("last", Optional[int], field(default=None)),  # noqa: UP045
        ("step", int, field(default=1)),
        ("seed", int, field(default=0)),
        ("synthetic", schema_of(SyntheticParams),
         field(default_factory=schema_of(SyntheticParams))),
    ])
    groups: list[tuple[str, Any]] = [
        ("dataset", dataset),
        ("sensors", SensorsConf),
        ("sigma", SigmaConf),
        ("calibration", CalibrationConf),
        ("fusion", Any),  # one schema per estimator: conf/fusion/<name>.yaml (fusion_params)
        ("depth", Any),  # one schema per stereo method: conf/depth/<name>.yaml (vision_params)
        ("vo", vo_schema()),  # vo.features and vo.refine: one schema per option
        ("imu", schema_of(ImuParams)),
        ("gps", schema_of(GpsParams)),
        ("faults", schema_of(FaultParams)),
        ("metrics", schema_of(MetricsParams)),
        ("paths", PathsConf),
        ("experiment", ExperimentConf),
        ("report", ReportConf),
        ("eval", EvalConf),
        ("cache", CacheConf),
        ("runtime", RuntimeConf),
    ]
    fields: list[tuple[str, Any, Any]] = [
        ("seed", int, field(default=0)),
        ("mode", str, field(default="run")),
    ]
    fields += [(name, tp, field(default=None) if tp is Any else field(default_factory=tp))
               for name, tp in groups]
    return make_dataclass("OdofuseConf", fields)


_REGISTERED = False


def register_configs() -> None:
    """Store ``base_config`` (the whole tree's schema) in Hydra's ConfigStore (idempotent)."""
    global _REGISTERED
    if _REGISTERED:
        return
    from odofuse.pipeline.fusion_params import fusion_schemas
    from odofuse.pipeline.vision_params import vision_schemas

    cs = ConfigStore.instance()
    base = _build_base()
    cs.store(name="base_config", node=base)
    for name, schema in fusion_schemas().items():
        cs.store(group="fusion", name=name, node=schema)
    for (group, name), schema in vision_schemas().items():
        cs.store(group=group, name=name, node=schema)
    _REGISTERED = True
