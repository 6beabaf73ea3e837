"""Open the drive a dataset config names: synthetic (generated once), KITTI odometry or raw.

``open_dataset`` takes the plain ``dataset`` mapping of a run's config (keys ``name``,
``root``, ``sequence``, ``date``, ``drive``, ``raw_root``, ``first``, ``last``, ``step``,
``seed``) and returns a :class:`~odofuse.data.sequence.Sequence`; read errors name the
folder being read.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from odofuse.data.loaders import (
    DatasetContents,
    load_kitti_odometry,
    load_kitti_raw,
    load_synthetic,
    odometry_contents,
    raw_contents,
)
from odofuse.data.sequence import Sequence
from odofuse.data.synthetic import SyntheticParams
from odofuse.errors import ConfigError, DataFormatError, MissingDataError, OdofuseError

__all__ = ["open_dataset", "dataset_contents", "raw_date", "raw_drive"]


def open_dataset(ds: Mapping[str, Any], cache_dir: Path,
                 synthetic: SyntheticParams | None = None, code: str = "",
                 n_jobs: int = 1, progress: Callable[[int], Any] | None = None) -> Sequence:
    """The drive of dataset config ``ds``.

    Parameters
    ----------
    ds : the ``dataset`` mapping. cache_dir : where a synthetic drive is generated (once).
    synthetic : its parameters (``dataset.synthetic``). code : a fingerprint of the
        generator's code, part of the synthetic drive's key. n_jobs : processes that render
        a synthetic drive (the files do not depend on it). progress : ``total -> bar``
        for the frames of a synthetic drive being generated (see :func:`load_synthetic`).
    """
    name = _check_keys(ds)
    if name == "synthetic":
        params = synthetic or SyntheticParams()
        seq = load_synthetic(Path(cache_dir), params, seed=int(ds["seed"]), code=code,
                             n_jobs=n_jobs, first=ds["first"], last=ds["last"],
                             step=ds["step"], progress=progress)
        return _check_nonempty(seq)
    root = Path(ds["root"])
    if name == "kitti_odometry":
        raw = Path(ds["raw_root"]) if ds["raw_root"] else None
        seq_dir = root / "sequences" / str(ds["sequence"])
        return _check_nonempty(_reading(seq_dir, lambda: load_kitti_odometry(
            root, str(ds["sequence"]), ds["first"], ds["last"], ds["step"], raw_root=raw)))
    date, drive = raw_drive(ds)
    return _check_nonempty(_reading(root / date, lambda: load_kitti_raw(
        root, date, drive, ds["first"], ds["last"], ds["step"])))


def _check_keys(ds: Mapping[str, Any]) -> str:
    """``dataset.name``, after checking the keys its kind needs (ConfigError naming them)."""
    name = ds["name"]
    if name == "synthetic":
        return name
    if name not in ("kitti_odometry", "kitti_raw"):
        raise ConfigError(f"dataset.name: unknown dataset {name!r}; use synthetic, "
                          "kitti_odometry or kitti_raw")
    if not ds["root"]:
        raise ConfigError(f"dataset.root: dataset {name} needs the folder of the data")
    if name == "kitti_odometry" and not ds["sequence"]:
        raise ConfigError("dataset.sequence: required for kitti_odometry (e.g. '06')")
    if name == "kitti_raw":
        raw_drive(ds)
    return name


def dataset_contents(ds: Mapping[str, Any]) -> DatasetContents:
    """What the configured drive's folders hold (:class:`DatasetContents`; nothing is read).

    Raises
    ------
    ConfigError
        When a key the dataset kind needs is unset or ``dataset.root`` is no folder.
    """
    name = _check_keys(ds)
    if name == "synthetic":
        return DatasetContents(True, True, True)
    root = Path(ds["root"])
    if not root.is_dir():
        raise ConfigError(f"dataset.root: {root} is not a folder")
    if name == "kitti_odometry":
        raw = Path(ds["raw_root"]) if ds["raw_root"] else None
        return odometry_contents(root, str(ds["sequence"]), raw)
    return raw_contents(root, *raw_drive(ds))


def raw_date(value: Any) -> str:
    """A KITTI raw date folder name ``YYYY_MM_DD``.

    YAML 1.1 (and so Hydra's override parser) reads ``dataset.date=2011_09_30`` as the
    integer 20110930; an 8-digit value is put back into ``YYYY_MM_DD``.
    """
    text = str(value)
    if len(text) == 8 and text.isdigit():
        return f"{text[:4]}_{text[4:6]}_{text[6:]}"
    return text


def raw_drive(ds: Mapping[str, Any]) -> tuple[str, str]:
    """``(date, drive)`` of a ``kitti_raw`` dataset config.

    ``dataset.drive`` is a drive number (``0020``, with ``dataset.date``) or
    ``DATE/DRIVE`` (``2011_09_28/0016``), the form a sweep over every drive uses.
    """
    drive = str(ds["drive"] or "")
    date = ds["date"]
    if "/" in drive:
        date, _, drive = drive.rpartition("/")
    if not date or not drive:
        raise ConfigError("dataset.date and dataset.drive: required for kitti_raw "
                          "(or dataset.drive=DATE/DRIVE)")
    return raw_date(date), drive


def _reading(where: Path, read: Any) -> Sequence:
    """``read()``; a bare validation error of the data types (a calibration with a zero
    baseline, say) becomes a :class:`DataFormatError` naming the folder being read."""
    try:
        return read()
    except (DataFormatError, MissingDataError, ConfigError):
        raise
    except OdofuseError as exc:
        raise DataFormatError(f"invalid data: {exc}", where) from exc


def _check_nonempty(seq: Sequence) -> Sequence:
    """The sequence, or :class:`MissingDataError` naming its source when it has < 2 frames."""
    if len(seq) < 2:
        raise MissingDataError(f"dataset {seq.name} ({seq.source}): {len(seq)} frame(s); "
                               "odometry needs at least 2")
    return seq
