"""Readers and writers of every KITTI text format odofuse uses (odometry and raw layouts).

Each reader returns plain arrays in KITTI's own frame spelling translated to odofuse names
(``calib_imu_to_velo.txt`` -> ``T_velo_imu``, ``calib_velo_to_cam.txt`` -> ``T_cam_velo``,
``poses/NN.txt`` -> ``T_cam0first_cam0``). Every malformed input raises
:class:`DataFormatError` naming the file and the 1-based line (or the missing key).
Writers produce files the readers read back exactly (shortest round-trip float repr).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from odofuse.core.geometry import make_T, nearest_rotation
from odofuse.core.types import StereoCalib
from odofuse.errors import DataFormatError
from odofuse.io.listing import nearest_listing

__all__ = [
    "OXTS_FIELDS",
    "ODOMETRY_CALIB_ORDER",
    "RectifiedCamCalib",
    "read_odometry_calib",
    "write_odometry_calib",
    "stereo_calib_from_projections",
    "read_times",
    "write_times",
    "read_poses",
    "write_poses",
    "read_raw_timestamps_ns",
    "read_raw_timestamps",
    "write_raw_timestamps",
    "read_oxts",
    "write_oxts",
    "read_calib_file",
    "write_calib_file",
    "read_cam_to_cam",
    "write_cam_to_cam",
    "read_rigid_calib",
    "write_rigid_calib",
    "T_cam0_imu_from_raw",
    "read_raw_calib",
    "list_files",
]

OXTS_FIELDS: tuple[str, ...] = (
    "lat", "lon", "alt", "roll", "pitch", "yaw", "vn", "ve", "vf", "vl", "vu",
    "ax", "ay", "az", "af", "al", "au", "wx", "wy", "wz", "wf", "wl", "wu",
    "pos_accuracy", "vel_accuracy", "navstat", "numsats", "posmode", "velmode", "orimode",
)
"""Column names of an OXTS record (30 values), in file order."""

ODOMETRY_CALIB_ORDER: tuple[str, ...] = ("P0", "P1", "P2", "P3", "Tr")
"""Meaning of the lines of an odometry ``calib.txt`` written without labels."""

_TS_RE = re.compile(r"^\d{4}-\d{2}-\d{2} \d{2}:\d{2}:\d{2}(\.\d{1,9})?$")


# ----------------------------------------------------------------------------- helpers
def _fmt(values: np.ndarray) -> str:
    """Shortest exact scientific repr of each value, space separated."""
    return " ".join(np.format_float_scientific(float(v), unique=True, exp_digits=2)
                    for v in np.ravel(values))


def _missing(what: str, path: Path) -> str:
    """``"missing file (FOLDER holds: a, b)"``: the error of a path that is not there."""
    near = nearest_listing(path)
    return f"missing {what}" + (f" ({near})" if near else "")


def _read_text_lines(path: Path) -> list[str]:
    path = Path(path)
    if not path.is_file():
        raise DataFormatError(_missing("file", path), path)
    try:
        return path.read_text(encoding="ascii").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFormatError(f"unreadable text file ({exc})", path) from exc


def _floats(text: str, path: Path, line: int, n: int | None = None) -> np.ndarray:
    """Parse whitespace-separated finite floats; ``n`` = required count."""
    parts = text.split()
    try:
        vals = np.array([float(p) for p in parts], dtype=float)
    except ValueError as exc:
        raise DataFormatError(f"not a number: {exc}", path, line) from exc
    if n is not None and len(vals) != n:
        raise DataFormatError(f"expected {n} values, got {len(vals)}", path, line)
    if not np.all(np.isfinite(vals)):
        raise DataFormatError("non-finite value (NaN or inf)", path, line)
    return vals


def _numbered_lines(path: Path) -> list[tuple[int, str]]:
    """Non-blank lines with their 1-based numbers."""
    return [(i + 1, s) for i, s in enumerate(_read_text_lines(path)) if s.strip()]


def _check_increasing(t: np.ndarray, path: Path, line_numbers: list[int]) -> None:
    bad = np.flatnonzero(np.diff(t) <= 0)
    if len(bad):
        i = int(bad[0]) + 1
        raise DataFormatError(
            f"timestamps not strictly increasing ({t[i]} after {t[i - 1]})", path,
            line_numbers[i])


def _write_lines(path: Path, lines: list[str]) -> None:
    Path(path).write_text("".join(s + "\n" for s in lines), encoding="ascii")


def list_files(folder: Path, suffix: str) -> list[Path]:
    """Sorted files ``*<suffix>`` of ``folder``; :class:`DataFormatError` if it is missing."""
    folder = Path(folder)
    if not folder.is_dir():
        raise DataFormatError(_missing("folder", folder), folder)
    return sorted(p for p in folder.iterdir() if p.name.endswith(suffix) and p.is_file())


# ----------------------------------------------------------------------- odometry calib
def read_odometry_calib(path: Path) -> dict[str, np.ndarray]:
    """Read an odometry ``calib.txt``: ``{"P0": (3, 4), "P1": (3, 4), ...}``.

    Lines are ``P0: v1 .. v12`` or, without labels, 12 values taken in the order
    :data:`ODOMETRY_CALIB_ORDER`. ``P0`` and ``P1`` are required; ``P2``, ``P3``, ``Tr``
    and other labelled lines (12 values each) are returned when present.
    """
    path = Path(path)
    out: dict[str, np.ndarray] = {}
    for k, (line, text) in enumerate(_numbered_lines(path)):
        label, sep, rest = text.partition(":")
        if sep:
            key = label.strip()
        elif k < len(ODOMETRY_CALIB_ORDER):
            key, rest = ODOMETRY_CALIB_ORDER[k], text
        else:
            raise DataFormatError("unlabelled line beyond P0 P1 P2 P3 Tr", path, line)
        out[key] = _floats(rest, path, line, 12).reshape(3, 4)
    for key in ("P0", "P1"):
        if key not in out:
            raise DataFormatError(f"calibration lacks {key}", path)
    return out


def write_odometry_calib(path: Path, mats: Mapping[str, np.ndarray], labels: bool = True) -> None:
    """Write (3, 4) matrices as ``calib.txt`` (``labels=False``: the unlabelled form, in the
    order of :data:`ODOMETRY_CALIB_ORDER`)."""
    if labels:
        lines = [f"{k}: {_fmt(np.asarray(v).reshape(12))}" for k, v in mats.items()]
    else:
        keys = [k for k in ODOMETRY_CALIB_ORDER if k in mats]
        if keys != list(ODOMETRY_CALIB_ORDER[: len(keys)]) or len(keys) != len(mats):
            raise DataFormatError("unlabelled calib needs keys P0, P1, ... in order", path)
        lines = [_fmt(np.asarray(mats[k]).reshape(12)) for k in keys]
    _write_lines(path, lines)


def stereo_calib_from_projections(P0: np.ndarray, P1: np.ndarray, image_size_px: tuple[int, int],
                                  T_cam0_imu: np.ndarray | None = None) -> StereoCalib:
    """Rectified stereo calibration from the (3, 4) projections of cam0 and cam1.

    ``K = P0[:, :3]``; baseline ``(P0[0, 3] - P1[0, 3]) / fx`` (m), i.e. ``-P1[0, 3] / fx``
    when ``P0`` has no translation (KITTI).
    """
    P0, P1 = np.asarray(P0, dtype=float), np.asarray(P1, dtype=float)
    return StereoCalib(K=P0[:, :3], baseline_m=(P0[0, 3] - P1[0, 3]) / P1[0, 0],
                       image_size_px=image_size_px, T_cam0_imu=T_cam0_imu)


# ------------------------------------------------------------------- times and poses
def read_times(path: Path) -> np.ndarray:
    """Odometry ``times.txt``: (N,) seconds, strictly increasing."""
    path = Path(path)
    rows = _numbered_lines(path)
    t = np.array([_floats(s, path, i, 1)[0] for i, s in rows], dtype=float)
    _check_increasing(t, path, [i for i, _ in rows])
    return t


def write_times(path: Path, t_s: np.ndarray) -> None:
    """Write (N,) seconds as ``times.txt`` (one value a line)."""
    _write_lines(path, [_fmt([v]) for v in np.asarray(t_s, dtype=float)])


def read_poses(path: Path) -> np.ndarray:
    """KITTI pose file (12 values a line, row-major 3x4) -> (N, 4, 4), e.g. ``T_cam0first_cam0``."""
    path = Path(path)
    rows = _numbered_lines(path)
    if not rows:
        raise DataFormatError("no poses", path)
    T = np.tile(np.eye(4), (len(rows), 1, 1))
    for k, (i, s) in enumerate(rows):
        T[k, :3, :] = _floats(s, path, i, 12).reshape(3, 4)
    return T


def write_poses(path: Path, T: np.ndarray) -> None:
    """Write (N, 4, 4) poses in KITTI format (top 3x4 rows, 12 values a line)."""
    T = np.asarray(T, dtype=float)
    _write_lines(path, [_fmt(Ti[:3, :].reshape(12)) for Ti in T])


# --------------------------------------------------------------------- raw timestamps
def read_raw_timestamps_ns(path: Path) -> np.ndarray:
    """Raw ``timestamps.txt`` (``YYYY-MM-DD hh:mm:ss.nnnnnnnnn``, UTC) -> (N,) int64 ns since
    the Unix epoch, exact; strictly increasing."""
    path = Path(path)
    rows = _numbered_lines(path)
    ns = np.empty(len(rows), dtype=np.int64)
    for k, (i, s) in enumerate(rows):
        s = s.strip()
        if not _TS_RE.match(s):
            raise DataFormatError(f"bad timestamp {s!r} (want YYYY-MM-DD hh:mm:ss.nnnnnnnnn)",
                                  path, i)
        try:
            ns[k] = np.datetime64(s.replace(" ", "T"), "ns").astype(np.int64)
        except ValueError as exc:
            raise DataFormatError(f"bad timestamp {s!r}: {exc}", path, i) from exc
    if not len(ns):
        raise DataFormatError("no timestamps", path)
    _check_increasing(ns, path, [i for i, _ in rows])
    return ns


def read_raw_timestamps(path: Path) -> np.ndarray:
    """Raw ``timestamps.txt`` -> (N,) float seconds since its first line (exact to the ns,
    since float64 keeps ns for spans up to ~100 days). Absolute times:
    :func:`read_raw_timestamps_ns`."""
    ns = read_raw_timestamps_ns(path)
    return (ns - ns[0]).astype(float) * 1e-9


def write_raw_timestamps(path: Path, t_ns: np.ndarray) -> None:
    """Write (N,) int64 ns since the Unix epoch as a raw ``timestamps.txt``."""
    t = np.asarray(t_ns).astype("datetime64[ns]")
    _write_lines(path, [str(v).replace("T", " ") for v in t])


# -------------------------------------------------------------------------------- OXTS
def read_oxts(oxts_dir: Path) -> np.ndarray:
    """OXTS records of a raw drive: ``oxts_dir/data/NNNNNNNNNN.txt`` -> (N, 30).

    Files must be numbered 0..N-1 without gaps; each holds one line of 30 finite values
    (columns :data:`OXTS_FIELDS`).
    """
    files = list_files(Path(oxts_dir) / "data", ".txt")
    if not files:
        raise DataFormatError("no OXTS records", Path(oxts_dir) / "data")
    out = np.empty((len(files), len(OXTS_FIELDS)))
    for k, f in enumerate(files):
        if f.stem != f"{k:010d}":
            raise DataFormatError(f"OXTS records not numbered 0..N-1: expected {k:010d}.txt", f)
        rows = _numbered_lines(f)
        if len(rows) != 1:
            raise DataFormatError(f"expected one line, got {len(rows)}", f)
        out[k] = _floats(rows[0][1], f, rows[0][0], len(OXTS_FIELDS))
    return out


def write_oxts(oxts_dir: Path, records: np.ndarray, t_ns: np.ndarray | None = None) -> None:
    """Write (N, 30) records as ``oxts_dir/data/*.txt`` plus ``dataformat.txt`` (and
    ``timestamps.txt`` when ``t_ns`` is given)."""
    records = np.asarray(records, dtype=float)
    if records.ndim != 2 or records.shape[1] != len(OXTS_FIELDS):
        raise DataFormatError(f"OXTS records must be (N, 30), got {records.shape}", oxts_dir)
    data = Path(oxts_dir) / "data"
    data.mkdir(parents=True, exist_ok=True)
    for k, rec in enumerate(records):
        (data / f"{k:010d}.txt").write_text(_fmt(rec) + "\n", encoding="ascii")
    _write_lines(Path(oxts_dir) / "dataformat.txt", [f"{n}:" for n in OXTS_FIELDS])
    if t_ns is not None:
        write_raw_timestamps(Path(oxts_dir) / "timestamps.txt", t_ns)


# ------------------------------------------------------------------ raw calibration
def read_calib_file(path: Path) -> dict[str, np.ndarray]:
    """Raw calibration file of ``key: v1 v2 ...`` lines -> ``{key: (k,) floats}``.

    Keys whose value is not numeric (``calib_time``) are skipped; a line without ``:`` or a
    numeric-looking value with a bad number is an error naming the line.
    """
    path = Path(path)
    out: dict[str, np.ndarray] = {}
    for i, s in _numbered_lines(path):
        key, sep, rest = s.partition(":")
        if not sep:
            raise DataFormatError("expected 'key: values'", path, i)
        key = key.strip()
        if key == "calib_time":
            continue
        out[key] = _floats(rest, path, i)
    return out


def write_calib_file(path: Path, entries: Mapping[str, np.ndarray],
                     calib_time: str = "01-Jan-2000 00:00:00") -> None:
    """Write ``key: values`` lines (after a ``calib_time`` line) readable by
    :func:`read_calib_file`."""
    lines = [f"calib_time: {calib_time}"]
    lines += [f"{k}: {_fmt(np.asarray(v))}" for k, v in entries.items()]
    _write_lines(path, lines)


def _need(d: Mapping[str, np.ndarray], key: str, n: int, path: Path) -> np.ndarray:
    if key not in d:
        raise DataFormatError(f"missing key {key!r}", path)
    if d[key].size != n:
        raise DataFormatError(f"key {key!r}: expected {n} values, got {d[key].size}", path)
    return d[key]


@dataclass(frozen=True)
class RectifiedCamCalib:
    """What odofuse needs from ``calib_cam_to_cam.txt``.

    Attributes
    ----------
    image_size_px : (width, height) of the rectified images (``S_rect_00``).
    P_rect_00, P_rect_01 : (3, 4) rectified projections of cam0 and cam1.
    R_rect_00 : (3, 3) rectifying rotation of cam0 (unrectified cam0 -> rectified cam0).
    """

    image_size_px: tuple[int, int]
    P_rect_00: np.ndarray
    P_rect_01: np.ndarray
    R_rect_00: np.ndarray


def read_cam_to_cam(path: Path) -> RectifiedCamCalib:
    """``calib_cam_to_cam.txt``; requires only S_rect_00, P_rect_00, P_rect_01, R_rect_00."""
    path = Path(path)
    d = read_calib_file(path)
    w, h = _need(d, "S_rect_00", 2, path)
    return RectifiedCamCalib(
        image_size_px=(int(round(w)), int(round(h))),
        P_rect_00=_need(d, "P_rect_00", 12, path).reshape(3, 4),
        P_rect_01=_need(d, "P_rect_01", 12, path).reshape(3, 4),
        R_rect_00=_need(d, "R_rect_00", 9, path).reshape(3, 3),
    )


def write_cam_to_cam(path: Path, cal: RectifiedCamCalib) -> None:
    """Write the keys of :class:`RectifiedCamCalib` as ``calib_cam_to_cam.txt``."""
    size = np.array(cal.image_size_px, dtype=float)
    write_calib_file(path, {"S_rect_00": size, "R_rect_00": cal.R_rect_00,
                            "P_rect_00": cal.P_rect_00, "S_rect_01": size,
                            "P_rect_01": cal.P_rect_01})


def read_rigid_calib(path: Path) -> np.ndarray:
    """``R:``/``T:`` calibration (``calib_imu_to_velo.txt`` = ``T_velo_imu``,
    ``calib_velo_to_cam.txt`` = ``T_cam_velo`` of the unrectified cam0) -> (4, 4)."""
    path = Path(path)
    d = read_calib_file(path)
    return make_T(_need(d, "R", 9, path).reshape(3, 3), _need(d, "T", 3, path))


def write_rigid_calib(path: Path, T: np.ndarray) -> None:
    """Write a (4, 4) transform as ``R:``/``T:`` lines."""
    T = np.asarray(T, dtype=float)
    write_calib_file(path, {"R": T[:3, :3], "T": T[:3, 3]})


def T_cam0_imu_from_raw(R_rect_00: np.ndarray, T_cam_velo: np.ndarray,
                        T_velo_imu: np.ndarray) -> np.ndarray:
    """Pose of the IMU in the rectified cam0: ``R_rect_00(4x4) @ T_cam_velo @ T_velo_imu``
    (pykitti's ``T_cam0_imu``), its rotation projected onto the nearest rotation: the product
    of KITTI's rounded matrices is orthonormal only to ~1e-7, and a rigid transform, as a
    ROS bag's quaternion carries it, is a rotation."""
    R4 = make_T(np.asarray(R_rect_00, dtype=float), np.zeros(3))
    T = R4 @ np.asarray(T_cam_velo, dtype=float) @ np.asarray(T_velo_imu, dtype=float)
    return make_T(nearest_rotation(T[:3, :3]), T[:3, 3])


def read_raw_calib(date_dir: Path) -> StereoCalib:
    """Rectified stereo calibration of one raw date folder, with ``T_cam0_imu``.

    Reads ``calib_cam_to_cam.txt``, ``calib_velo_to_cam.txt``, ``calib_imu_to_velo.txt``.
    """
    date_dir = Path(date_dir)
    cam = read_cam_to_cam(date_dir / "calib_cam_to_cam.txt")
    T_cam_velo = read_rigid_calib(date_dir / "calib_velo_to_cam.txt")
    T_velo_imu = read_rigid_calib(date_dir / "calib_imu_to_velo.txt")
    return stereo_calib_from_projections(
        cam.P_rect_00, cam.P_rect_01, cam.image_size_px,
        T_cam0_imu_from_raw(cam.R_rect_00, T_cam_velo, T_velo_imu))
