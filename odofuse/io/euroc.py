"""EuRoC MAV files (the ASL layout): each sensor's ``sensor.yaml`` and ``data.csv``.

One sequence (``MH_01_easy/mav0``)::

    cam0/sensor.yaml, cam0/data.csv (#timestamp [ns],filename), cam0/data/<ns>.png
    cam1/...                                          (the right camera, the same layout)
    imu0/sensor.yaml, imu0/data.csv (#timestamp [ns], w_RS_S_x..z [rad s^-1],
                                     a_RS_S_x..z [m s^-2])
    state_groundtruth_estimate0/sensor.yaml, data.csv (#timestamp, p_RS_R_x..z [m],
        q_RS_w, q_RS_x, q_RS_y, q_RS_z, v_RS_R_x..z [m s^-1], b_w_RS_S_x..z, b_a_RS_S_x..z)

``sensor.yaml`` is OpenCV-flavoured YAML (a ``%YAML:1.0`` first line, skipped here):
``T_BS`` (``rows: 4``, ``cols: 4``, ``data`` row-major), the sensor's pose in the body
frame; a camera adds ``rate_hz``, ``resolution`` [width, height], ``camera_model``
(pinhole), ``intrinsics`` [fu, fv, cu, cv], ``distortion_model`` (radial-tangential) and
``distortion_coefficients`` [k1, k2, p1, p2]. Times are integer nanoseconds. The ``write_*``
functions write the same layout (odofuse's drives in EuRoC form, and the tests).
"""

from __future__ import annotations

import shutil
from collections.abc import Sequence as Seq
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from odofuse.errors import DataFormatError
from odofuse.io.kalibr import _floats, _transform

__all__ = ["EurocCamera", "EurocTruth", "IMU_HEADER", "RADTAN_MODELS", "TRUTH_HEADER",
           "read_camera", "read_T_BS", "read_csv", "read_image_list", "read_imu_csv",
           "read_truth_csv", "write_camera", "write_imu", "write_truth"]

RADTAN_MODELS = ("radial-tangential", "radtan", "plumb_bob")
"""Names of the pinhole radial-tangential model ``[k1, k2, p1, p2]`` that are accepted."""

IMU_HEADER = ("#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
              "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]")
TRUTH_HEADER = ("#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], "
                "q_RS_y [], q_RS_z [], v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], "
                "v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad s^-1], "
                "b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], "
                "b_a_RS_S_z [m s^-2]")


def _load(path: Path) -> dict[str, Any]:
    path = Path(path)
    if not path.is_file():
        raise DataFormatError("no such sensor.yaml", path)
    text = path.read_text()
    skipped = 0
    if text.startswith("%YAML:"):  # OpenCV's directive, which PyYAML does not parse
        text, skipped = text.split("\n", 1)[1] if "\n" in text else "", 1
    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        line = getattr(getattr(exc, "problem_mark", None), "line", None)
        raise DataFormatError(f"not valid YAML: {exc}", path,
                              None if line is None else line + 1 + skipped) from exc
    if not isinstance(doc, dict):
        raise DataFormatError("expected a mapping at the top level", path)
    return doc


def _key(doc: dict[str, Any], key: str, path: Path) -> Any:
    if key not in doc:
        raise DataFormatError(f"{key}: missing", path)
    return doc[key]


def read_T_BS(path: Path) -> np.ndarray:
    """(4, 4) ``T_BS`` of a ``sensor.yaml``: the sensor's pose in the body frame."""
    path = Path(path)
    node = _key(_load(path), "T_BS", path)
    if not isinstance(node, dict) or node.get("rows") != 4 or node.get("cols") != 4:
        raise DataFormatError("T_BS: expected rows: 4, cols: 4 and data (16 numbers, "
                              f"row-major), got {node!r}", path)
    return _transform(_key(node, "data", path), path, "T_BS.data")


@dataclass(frozen=True)
class EurocCamera:
    """A camera's ``sensor.yaml``.

    Attributes
    ----------
    K : (3, 3) intrinsics. D : (4,) radial-tangential ``[k1, k2, p1, p2]``.
    size_px : (width, height). T_B_S : (4, 4) the camera's pose in the body frame.
    rate_hz : the frame rate it states.
    """

    K: np.ndarray
    D: np.ndarray
    size_px: tuple[int, int]
    T_B_S: np.ndarray
    rate_hz: float


def read_camera(path: Path) -> EurocCamera:
    """The :class:`EurocCamera` of a camera's ``sensor.yaml``.

    Raises
    ------
    DataFormatError
        Naming the file and key: a missing key, a malformed ``T_BS``, a camera model other
        than pinhole, a distortion model other than radial-tangential (``equidistant``, the
        fisheye model of other ASL datasets, is not supported), or bad intrinsics.
    """
    path = Path(path)
    doc = _load(path)
    model = str(doc.get("camera_model", "pinhole"))
    if model != "pinhole":
        raise DataFormatError(f"camera_model: {model!r}; only pinhole cameras are supported",
                              path)
    dmodel = str(_key(doc, "distortion_model", path))
    if dmodel not in RADTAN_MODELS:
        raise DataFormatError(f"distortion_model: {dmodel!r} is not supported; only "
                              f"radial-tangential [k1, k2, p1, p2] ({', '.join(RADTAN_MODELS)})",
                              path)
    coeffs = _key(doc, "distortion_coefficients", path)
    D = _floats(coeffs, 4, path, "distortion_coefficients")
    fu, fv, cu, cv = _floats(_key(doc, "intrinsics", path), 4, path, "intrinsics")
    if fu <= 0 or fv <= 0:
        raise DataFormatError(f"intrinsics: fu, fv must be > 0, got {[fu, fv, cu, cv]}", path)
    res = _floats(_key(doc, "resolution", path), 2, path, "resolution")
    if np.any(res <= 0) or np.any(res != np.round(res)):
        raise DataFormatError(f"resolution: expected [width, height] in pixels, got "
                              f"{res.tolist()}", path)
    rate = _floats(doc.get("rate_hz", 0.0), 1, path, "rate_hz")[0]
    K = np.array([[fu, 0.0, cu], [0.0, fv, cv], [0.0, 0.0, 1.0]])
    return EurocCamera(K, D, (int(res[0]), int(res[1])), read_T_BS(path), float(rate))


def read_csv(path: Path, n_values: int) -> tuple[np.ndarray, np.ndarray]:
    """``(t_ns, values)`` of a numeric ``data.csv``: (N,) int64 nanoseconds, strictly
    increasing, and (N, n_values) finite floats. Lines starting with ``#`` and blank lines
    are skipped; ``\\r\\n`` endings are accepted.

    Raises
    ------
    DataFormatError
        Naming the file and line: a missing file, a line with another number of fields, a
        field that is not a number, a NaN or infinity, or a time that does not increase.
    """
    path = Path(path)
    if not path.is_file():
        raise DataFormatError("no such file", path)
    t: list[int] = []
    rows: list[list[float]] = []
    lns: list[int] = []
    with path.open() as fh:
        for ln, raw in enumerate(fh, start=1):
            line = raw.strip()
            if not line or line.startswith("#"):
                continue
            fields = line.split(",")
            if len(fields) != n_values + 1:
                raise DataFormatError(f"expected {n_values + 1} comma-separated fields, got "
                                      f"{len(fields)}: {line[:80]!r}", path, ln)
            try:
                t.append(int(fields[0]))
                rows.append([float(f) for f in fields[1:]])
            except ValueError as exc:
                raise DataFormatError(f"not a number ({exc}): {line[:80]!r}", path, ln) from exc
            lns.append(ln)
    if not t:
        raise DataFormatError("no records", path)
    values = np.array(rows, dtype=float).reshape(len(t), n_values)
    t_ns = np.array(t, dtype=np.int64)
    bad = np.flatnonzero(~np.isfinite(values).all(axis=1))
    if len(bad):
        raise DataFormatError(f"non-finite value: {values[bad[0]].tolist()}", path, lns[bad[0]])
    back = np.flatnonzero(np.diff(t_ns) <= 0)
    if len(back):
        k = back[0] + 1
        raise DataFormatError(f"timestamp {t_ns[k]} does not increase (previous "
                              f"{t_ns[k - 1]})", path, lns[k])
    return t_ns, values


def read_image_list(cam_dir: Path) -> tuple[np.ndarray, list[Path]]:
    """``(t_ns, paths)`` of a camera folder's ``data.csv`` (``#timestamp [ns],filename``);
    every listed image must be in ``data/`` (DataFormatError naming the line)."""
    path = Path(cam_dir) / "data.csv"
    if not path.is_file():
        raise DataFormatError("no such file", path)
    t: list[int] = []
    files: list[Path] = []
    with path.open() as fh:
        for ln, raw in enumerate(fh, start=1):
            line = raw.strip()
            if not line or line.startswith("#"):
                continue
            fields = [f.strip() for f in line.split(",")]
            if len(fields) != 2 or not fields[0].isdigit() or not fields[1]:
                raise DataFormatError(f"expected 'timestamp [ns],filename', got {line[:80]!r}",
                                      path, ln)
            stamp = int(fields[0])
            if t and stamp <= t[-1]:
                raise DataFormatError(f"timestamp {stamp} does not increase (previous "
                                      f"{t[-1]})", path, ln)
            image = Path(cam_dir) / "data" / fields[1]
            if not image.is_file():
                raise DataFormatError(f"image {image} is not there", path, ln)
            t.append(stamp)
            files.append(image)
    if not t:
        raise DataFormatError("no images listed", path)
    return np.array(t, dtype=np.int64), files


def read_imu_csv(imu_dir: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(t_ns, gyro_radps, accel_mps2)`` of ``imu0/data.csv`` (the IMU frame S)."""
    t_ns, v = read_csv(Path(imu_dir) / "data.csv", 6)
    return t_ns, v[:, 0:3], v[:, 3:6]


@dataclass(frozen=True)
class EurocTruth:
    """``state_groundtruth_estimate0``: the pose and velocity of its sensor S in the world R.

    Attributes
    ----------
    t_ns : (N,) int64. p_R_m : (N, 3) position. q_wxyz : (N, 4) unit quaternion of
    ``R_RS`` (w first). v_R_mps : (N, 3) velocity in R.
    """

    t_ns: np.ndarray
    p_R_m: np.ndarray
    q_wxyz: np.ndarray
    v_R_mps: np.ndarray


def read_truth_csv(truth_dir: Path) -> EurocTruth:
    """The ground-truth estimate (16 values a record; the bias columns are not kept).

    Raises
    ------
    DataFormatError
        As :func:`read_csv`, and for a quaternion whose norm is not 1 (to 1e-3).
    """
    path = Path(truth_dir) / "data.csv"
    t_ns, v = read_csv(path, 16)
    q = v[:, 3:7]
    norm = np.linalg.norm(q, axis=1)
    bad = np.flatnonzero(np.abs(norm - 1.0) > 1e-3)
    if len(bad):
        raise DataFormatError(f"record {bad[0]} (t {t_ns[bad[0]]} ns): quaternion norm "
                              f"{norm[bad[0]]:.6f}, not 1", path)
    return EurocTruth(t_ns, v[:, 0:3], q / norm[:, None], v[:, 7:10])


# ----------------------------------------------------------------------------- writers
def _yaml_T(T: np.ndarray) -> dict[str, Any]:
    return {"cols": 4, "rows": 4, "data": [float(x) for x in np.asarray(T, float).ravel()]}


def _write_yaml(path: Path, doc: dict[str, Any]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("%YAML:1.0\n" + yaml.safe_dump(doc, sort_keys=False,
                                                   default_flow_style=None))


def write_camera(cam_dir: Path, cam: EurocCamera, t_ns: Seq[int], pngs: Seq[Path],
                 comment: str = "") -> None:
    """Write a camera folder: ``sensor.yaml``, ``data.csv`` and ``data/<ns>.png`` (copies)."""
    cam_dir = Path(cam_dir)
    (cam_dir / "data").mkdir(parents=True, exist_ok=True)
    K = cam.K
    _write_yaml(cam_dir / "sensor.yaml", {
        "sensor_type": "camera", "comment": comment, "T_BS": _yaml_T(cam.T_B_S),
        "rate_hz": float(cam.rate_hz), "resolution": [int(v) for v in cam.size_px],
        "camera_model": "pinhole",
        "intrinsics": [float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2])],
        "distortion_model": "radial-tangential",
        "distortion_coefficients": [float(d) for d in cam.D]})
    lines = ["#timestamp [ns],filename"]
    for t, src in zip(t_ns, pngs, strict=True):
        shutil.copyfile(src, cam_dir / "data" / f"{int(t)}.png")
        lines.append(f"{int(t)},{int(t)}.png")
    (cam_dir / "data.csv").write_text("\n".join(lines) + "\n")


def write_imu(imu_dir: Path, T_B_S: np.ndarray, rate_hz: float, t_ns: np.ndarray,
              gyro_radps: np.ndarray, accel_mps2: np.ndarray) -> None:
    """Write ``imu0``: ``sensor.yaml`` (``T_BS``, ``rate_hz``) and ``data.csv``."""
    imu_dir = Path(imu_dir)
    _write_yaml(imu_dir / "sensor.yaml", {"sensor_type": "imu", "T_BS": _yaml_T(T_B_S),
                                          "rate_hz": float(rate_hz)})
    rows = [IMU_HEADER] + [f"{int(t)}," + ",".join(repr(float(x)) for x in (*w, *a))
                           for t, w, a in zip(t_ns, gyro_radps, accel_mps2, strict=True)]
    (imu_dir / "data.csv").write_text("\n".join(rows) + "\n")


def write_truth(truth_dir: Path, truth: EurocTruth, T_B_S: np.ndarray | None = None) -> None:
    """Write ``state_groundtruth_estimate0``: ``sensor.yaml`` (``T_BS``, identity by
    default) and ``data.csv`` (zero bias columns)."""
    truth_dir = Path(truth_dir)
    _write_yaml(truth_dir / "sensor.yaml", {
        "sensor_type": "visual-inertial", "T_BS": _yaml_T(np.eye(4) if T_B_S is None
                                                          else T_B_S)})
    rows = [TRUTH_HEADER]
    for k, t in enumerate(truth.t_ns):
        vals = (*truth.p_R_m[k], *truth.q_wxyz[k], *truth.v_R_mps[k], *np.zeros(6))
        rows.append(f"{int(t)}," + ",".join(repr(float(x)) for x in vals))
    (truth_dir / "data.csv").write_text("\n".join(rows) + "\n")
