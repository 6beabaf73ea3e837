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
    ODOMETRY_TO_RAW,
    DatasetContents,
    load_kitti_odometry,
    load_kitti_raw,
    load_synthetic,
    odometry_base,
    odometry_contents,
    raw_contents,
)
from odofuse.data.sequence import Sequence
from odofuse.errors import ConfigError, DataFormatError, MissingDataError, OdofuseError
from odofuse.io.listing import found_in, holds, nearest_listing
from odofuse.sim.params import SyntheticParams

__all__ = ["open_dataset", "dataset_contents", "normalize_dataset", "odometry_sequence",
           "raw_date", "raw_drive", "check_location"]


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
    if name == "rosbag":
        from odofuse.data.rosbag import load_rosbag

        bag = Path(str(ds["path"]))
        return _check_nonempty(_reading(bag, lambda: load_rosbag(
            bag, ds["topics"], ds["kalibr"], ds["first"], ds["last"], ds["step"],
            str(ds.get("on_bad_sample") or "error"))))
    if name == "euroc":
        from odofuse.data.euroc import load_euroc

        asl = Path(str(ds["path"]))
        return _check_nonempty(_reading(asl, lambda: load_euroc(
            asl, ds["first"], ds["last"], ds["step"])))
    check_location(ds)
    root = Path(ds["root"])
    if name == "kitti_odometry":
        raw = Path(ds["raw_root"]) if ds["raw_root"] else None
        seq = odometry_sequence(ds["sequence"])
        seq_dir = odometry_base(root) / "sequences" / seq
        return _check_nonempty(_reading(seq_dir, lambda: load_kitti_odometry(
            root, seq, ds["first"], ds["last"], ds["step"], raw_root=raw)))
    date, drive = raw_drive(ds)
    return _check_nonempty(_reading(root / date, lambda: load_kitti_raw(
        root, date, drive, ds["first"], ds["last"], ds["step"])))


def _check_keys(ds: Mapping[str, Any]) -> str:
    """``dataset.name``, after checking the keys its kind needs (ConfigError naming them)."""
    name = ds["name"]
    if name == "synthetic":
        return name
    if name == "rosbag":
        if not ds.get("path") or not str(ds["path"]).strip():
            raise ConfigError("dataset.path: unset; dataset=rosbag needs the bag (a ROS 1 "
                              ".bag file or a ROS 2 bag folder), e.g. dataset.path=drive.bag")
        return name
    if name == "euroc":
        if not ds.get("path") or not str(ds["path"]).strip():
            raise ConfigError("dataset.path: unset; dataset=euroc needs the sequence's ASL "
                              "folder (the one holding mav0), e.g. dataset.path=MH_01_easy")
        return name
    if name not in ("kitti_odometry", "kitti_raw"):
        raise ConfigError(f"dataset.name: unknown dataset {name!r}; use synthetic, "
                          "kitti_odometry, kitti_raw, rosbag or euroc")
    if not ds["root"] or not str(ds["root"]).strip():
        layout = ("the one holding dataset/sequences/NN" if name == "kitti_odometry" else
                  "the one holding <date>/<date>_drive_<drive>_sync")
        state = "unset" if ds["root"] is None else "empty"
        raise ConfigError(f"dataset.root: {state}; dataset={name} needs the folder of the data "
                          f"({layout}), e.g. dataset.root=/data/kitti/"
                          f"{'odometry' if name == 'kitti_odometry' else 'raw'}")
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
        return DatasetContents(True, True, True, speed=True)
    if name == "rosbag":
        from odofuse.data.rosbag import rosbag_contents

        return rosbag_contents(Path(str(ds["path"])), ds["topics"])
    if name == "euroc":
        from odofuse.data.euroc import euroc_contents

        return euroc_contents(Path(str(ds["path"])))
    check_location(ds)
    root = Path(ds["root"])
    if name == "kitti_odometry":
        raw = Path(ds["raw_root"]) if ds["raw_root"] else None
        return odometry_contents(root, odometry_sequence(ds["sequence"]), raw)
    return raw_contents(root, *raw_drive(ds))


def normalize_dataset(ds: Mapping[str, Any]) -> dict[str, Any]:
    """A copy of ``ds`` with its drive names in the form the folders use (what a run's
    ``config.yaml`` records): ``dataset.sequence=6`` is ``"06"`` (:func:`odometry_sequence`),
    ``dataset.drive=20`` is ``"0020"`` and an 8-digit ``dataset.date`` is ``YYYY_MM_DD``
    (:func:`raw_date`). The readers accept either form."""
    out = dict(ds)
    if out.get("name") == "kitti_odometry" and out.get("sequence") is not None:
        out["sequence"] = odometry_sequence(out["sequence"])
    if out.get("name") == "kitti_raw":
        drive = str(out["drive"]) if out.get("drive") is not None else None
        if drive is not None:
            date, sep, number = drive.rpartition("/")
            number = number.zfill(4) if number.isdigit() else number
            out["drive"] = f"{raw_date(date)}{sep}{number}" if sep else number
        if out.get("date") is not None:
            out["date"] = raw_date(out["date"])
    return out


def odometry_sequence(value: Any) -> str:
    """A KITTI odometry sequence name: ``6``, ``"6"`` and ``"06"`` are ``"06"``."""
    text = str(value).strip()
    return text.zfill(2) if text.isdigit() else text


def check_location(ds: Mapping[str, Any]) -> None:
    """Fail when the folders a KITTI dataset config names are not there, saying what is.

    Raises
    ------
    ConfigError
        Naming the key that is wrong and listing what its parent folder holds
        (``dataset.sequence: sequence 07 not found under ROOT/sequences; found: 06``).
    """
    root = Path(str(ds["root"]))
    if not root.is_dir():
        what = "is a file, not a folder" if root.exists() else "does not exist"
        near = nearest_listing(root)
        raise ConfigError(f"dataset.root: {root} {what}" + (f" ({near})" if near else ""))
    if ds["name"] == "kitti_odometry":
        base = odometry_base(root)
        sequences = base / "sequences"
        if not sequences.is_dir():
            raise ConfigError(f"dataset.root: no KITTI odometry sequences under {root} (looked "
                              f"for {root / 'dataset' / 'sequences'} and {root / 'sequences'}); "
                              f"{root} {holds(root)}")
        seq = odometry_sequence(ds["sequence"])
        if not (sequences / seq).is_dir():
            raise ConfigError(f"dataset.sequence: sequence {seq} not found under {sequences}; "
                              + found_in(sequences, keep=Path.is_dir))
        if ds.get("raw_root"):
            _check_raw_root(Path(str(ds["raw_root"])), seq)
        return
    if ds["name"] != "kitti_raw":
        return
    date, drive = raw_drive(ds)
    date_dir = root / date
    if not any(root.glob("*/*_drive_*_sync")):
        raise ConfigError(f"dataset.root: no KITTI raw drives under {root} (looked for "
                          f"{root}/<date>/<date>_drive_<drive>_sync); {root} {holds(root)}")
    if not date_dir.is_dir():
        dates = found_in(root, keep=lambda p: p.is_dir() and any(p.glob("*_drive_*_sync")))
        raise ConfigError(f"dataset.date: no date folder {date} under {root}; {dates}")
    if not (date_dir / f"{date}_drive_{drive}_sync").is_dir():
        prefix = f"{date}_drive_"
        drives = found_in(date_dir, keep=lambda p: p.is_dir() and p.name.startswith(prefix)
                          and p.name.endswith("_sync"),
                          name=lambda p: p.name[len(prefix):-len("_sync")], limit=20)
        raise ConfigError(f"dataset.drive: drive {drive} ({date}_drive_{drive}_sync) not "
                          f"found under {date_dir}; {drives}")


def _check_raw_root(raw_root: Path, sequence: str) -> None:
    """``dataset.raw_root`` holds the OXTS of the raw drive ``sequence`` was cut from (a
    sequence without one, 03 or a test sequence, is not checked here)."""
    if not raw_root.is_dir():
        near = nearest_listing(raw_root)
        raise ConfigError(f"dataset.raw_root: {raw_root} does not exist"
                          + (f" ({near})" if near else ""))
    r = ODOMETRY_TO_RAW.get(sequence)
    if r is None:
        return
    date_dir = raw_root / r.date
    oxts = date_dir / f"{r.date}_drive_{r.drive}_sync" / "oxts"
    if not oxts.is_dir():
        where = date_dir if date_dir.is_dir() else raw_root
        raise ConfigError(f"dataset.raw_root: sequence {sequence} is raw drive "
                          f"{r.date}_drive_{r.drive}, but {oxts} is not there; "
                          f"{where} {holds(where)}")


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
    ``DATE/DRIVE`` (``2011_09_28/0016``), the form a sweep over every drive uses; a
    number is four digits (``20`` is ``0020``).
    """
    drive = str(ds["drive"] or "").strip()
    date = ds["date"]
    if "/" in drive:
        date, _, drive = drive.rpartition("/")
    if not date or not drive:
        raise ConfigError("dataset.date and dataset.drive: required for kitti_raw "
                          "(or dataset.drive=DATE/DRIVE)")
    return raw_date(date), drive.zfill(4) if drive.isdigit() else drive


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
