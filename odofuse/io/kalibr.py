"""Kalibr calibration files: ``camchain.yaml`` (stereo + camera-IMU) and ``imu.yaml``.

``camchain.yaml`` holds ``cam0`` and ``cam1``, each with ``camera_model``, ``intrinsics``
``[fu, fv, pu, pv]``, ``distortion_model``, ``distortion_coeffs``, ``resolution``
``[width, height]`` and ``rostopic``; ``cam0`` has ``T_cam_imu`` (the IMU in cam0, 4x4)
and ``cam1`` has ``T_cn_cnm1`` (cam0 in cam1, 4x4). ``imu.yaml`` holds ``imu0`` with its
``rostopic``, ``update_rate`` and noise densities.

Cameras must be pinhole with radtan distortion (or none). :func:`read_camchain` gives the
calibration of a pair that is already rectified (zero distortion, equal intrinsics,
``T_cn_cnm1`` a pure x-translation); :func:`read_camchain_pair` gives any such pair as
calibrated, for :func:`odofuse.vision.rectify.rectify_stereo`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from odofuse.core.types import StereoCalib
from odofuse.errors import DataFormatError

__all__ = ["KalibrImu", "KalibrStereo", "read_camchain", "read_camchain_pair", "read_kalibr_imu",
           "write_camchain"]

_ROT_TOL = 1e-6
_OFFSET_TOL_M = 1e-6


def _load(path: Path) -> dict[str, Any]:
    path = Path(path)
    if not path.is_file():
        raise DataFormatError("no such Kalibr file", path)
    try:
        doc = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        line = getattr(getattr(exc, "problem_mark", None), "line", None)
        raise DataFormatError(f"not valid YAML: {exc}", path,
                              None if line is None else line + 1) from exc
    if not isinstance(doc, dict):
        raise DataFormatError("expected a mapping at the top level", path)
    return doc


def _get(node: dict[str, Any], key: str, path: Path, where: str) -> Any:
    if not isinstance(node, dict) or key not in node:
        raise DataFormatError(f"{where}.{key}: missing", path)
    return node[key]


def _floats(value: Any, n: int, path: Path, key: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float).ravel()
    except (TypeError, ValueError) as exc:
        raise DataFormatError(f"{key}: not numbers: {value!r}", path) from exc
    if arr.size != n or not np.all(np.isfinite(arr)):
        raise DataFormatError(f"{key}: expected {n} finite numbers, got {value!r}", path)
    return arr


def _transform(value: Any, path: Path, key: str) -> np.ndarray:
    T = _floats(value, 16, path, key).reshape(4, 4)
    R = T[:3, :3]
    if (not np.allclose(T[3], [0, 0, 0, 1]) or abs(np.linalg.det(R) - 1) > 1e-3
            or not np.allclose(R.T @ R, np.eye(3), atol=1e-3)):
        raise DataFormatError(f"{key}: not a rigid transform (rotation + translation)", path)
    return T


def _camera(doc: dict[str, Any], name: str,
            path: Path) -> tuple[np.ndarray, np.ndarray, tuple[int, int]]:
    """``(intrinsics [fu, fv, pu, pv], radtan distortion, (width, height))`` of ``name``."""
    cam = _get(doc, name, path, "camchain")
    model = _get(cam, "camera_model", path, name)
    if model != "pinhole":
        raise DataFormatError(f"{name}.camera_model: {model!r}; only pinhole cameras are "
                              "supported", path)
    coeffs = cam.get("distortion_coeffs", []) or []
    dist = _floats(coeffs, len(coeffs), path, f"{name}.distortion_coeffs")
    dmodel = cam.get("distortion_model", "radtan")
    if np.any(dist != 0) and (dmodel != "radtan" or len(dist) != 4):
        raise DataFormatError(f"{name}.distortion_model: {dmodel!r} with {len(dist)} "
                              "coefficients; only radtan [k1, k2, p1, p2] is supported", path)
    intr = _floats(_get(cam, "intrinsics", path, name), 4, path, f"{name}.intrinsics")
    if intr[0] <= 0 or intr[1] <= 0:
        raise DataFormatError(f"{name}.intrinsics: fu, fv must be > 0, got {intr.tolist()}",
                              path)
    res = _floats(_get(cam, "resolution", path, name), 2, path, f"{name}.resolution")
    if np.any(res <= 0) or np.any(res != np.round(res)):
        raise DataFormatError(f"{name}.resolution: expected [width, height] in pixels, got "
                              f"{res.tolist()}", path)
    return intr, np.pad(dist, (0, 4 - len(dist))) if len(dist) < 4 else dist, \
        (int(res[0]), int(res[1]))


def _K(intr: np.ndarray) -> np.ndarray:
    fu, fv, pu, pv = intr
    return np.array([[fu, 0.0, pu], [0.0, fv, pv], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class KalibrStereo:
    """A Kalibr stereo pair as calibrated (possibly unrectified).

    Attributes
    ----------
    K0, K1 : (3, 3) intrinsics. D0, D1 : (4,) radtan distortion ``[k1, k2, p1, p2]``.
    size_px : (width, height). T_cam1_cam0 : (4, 4) ``cam1.T_cn_cnm1``.
    T_cam0_imu : (4, 4) ``cam0.T_cam_imu`` or None.
    """

    K0: np.ndarray
    D0: np.ndarray
    K1: np.ndarray
    D1: np.ndarray
    size_px: tuple[int, int]
    T_cam1_cam0: np.ndarray
    T_cam0_imu: np.ndarray | None

    def problems(self) -> list[str]:
        """Why the pair is not rectified as it is (empty when it is)."""
        out = []
        if np.any(self.D0 != 0) or np.any(self.D1 != 0):
            out.append(f"distortion_coeffs {self.D0.tolist()} / {self.D1.tolist()} are not "
                       "zero")
        if not np.allclose(self.K0, self.K1, rtol=0, atol=1e-9):
            out.append("cam0/cam1 intrinsics differ")
        T = self.T_cam1_cam0
        if (not np.allclose(T[:3, :3], np.eye(3), atol=_ROT_TOL)
                or np.any(np.abs(T[1:3, 3]) > _OFFSET_TOL_M)):
            out.append("cam1.T_cn_cnm1: the cameras are rotated or offset off the x axis")
        return out


def read_camchain_pair(path: Path) -> KalibrStereo:
    """The stereo pair of a Kalibr ``camchain.yaml`` as calibrated (:class:`KalibrStereo`).

    Raises
    ------
    DataFormatError
        Naming the file and key: a missing key, a malformed matrix, a camera model other
        than pinhole-radtan, different resolutions, or cam1 not to the right of cam0.
    """
    path = Path(path)
    doc = _load(path)
    intr0, d0, size0 = _camera(doc, "cam0", path)
    intr1, d1, size1 = _camera(doc, "cam1", path)
    if size0 != size1:
        raise DataFormatError(f"cam0/cam1: resolution {size0} vs {size1} differ", path)
    T10 = _transform(_get(doc["cam1"], "T_cn_cnm1", path, "cam1"), path, "cam1.T_cn_cnm1")
    if -float(T10[0, 3]) <= 0:
        raise DataFormatError(f"cam1.T_cn_cnm1: cam1 is not to the right of cam0 "
                              f"(x offset {-float(T10[0, 3])} m)", path)
    T_cam0_imu = None
    if "T_cam_imu" in doc["cam0"]:
        T_cam0_imu = _transform(doc["cam0"]["T_cam_imu"], path, "cam0.T_cam_imu")
    return KalibrStereo(_K(intr0), d0, _K(intr1), d1, size0, T10, T_cam0_imu)


def read_camchain(path: Path) -> StereoCalib:
    """The stereo calibration of a Kalibr ``camchain.yaml`` that describes a rectified pair.

    ``K`` from ``cam0.intrinsics``, baseline ``-cam1.T_cn_cnm1[0, 3]`` (cam1 to the right
    of cam0), ``T_cam0_imu = cam0.T_cam_imu`` (None when absent). For an unrectified pair
    use :func:`read_camchain_pair` and :func:`odofuse.vision.rectify.rectify_stereo`.

    Raises
    ------
    DataFormatError
        As :func:`read_camchain_pair`, and for a pair that is not rectified (distortion,
        unequal intrinsics, rotated or offset cameras).
    """
    pair = read_camchain_pair(path)
    problems = pair.problems()
    if problems:
        raise DataFormatError("not a rectified pair: " + "; ".join(problems), path)
    return StereoCalib(K=pair.K0, baseline_m=-float(pair.T_cam1_cam0[0, 3]),
                       image_size_px=pair.size_px, T_cam0_imu=pair.T_cam0_imu)


def write_camchain(path: Path, calib: StereoCalib, topics: tuple[str, str] = (
        "/cam0/image_raw", "/cam1/image_raw")) -> None:
    """Write ``calib`` as a Kalibr ``camchain.yaml`` (pinhole, zero radtan distortion)."""
    K = calib.K
    intr = [float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2])]
    T10 = np.eye(4)
    T10[0, 3] = -calib.baseline_m
    cams: dict[str, Any] = {}
    for i, topic in enumerate(topics):
        cams[f"cam{i}"] = {"camera_model": "pinhole", "intrinsics": intr,
                           "distortion_model": "radtan", "distortion_coeffs": [0.0] * 4,
                           "resolution": list(calib.image_size_px), "rostopic": topic}
    if calib.T_cam0_imu is not None:
        cams["cam0"]["T_cam_imu"] = np.asarray(calib.T_cam0_imu).tolist()
    cams["cam1"]["T_cn_cnm1"] = T10.tolist()
    Path(path).write_text(yaml.safe_dump(cams, sort_keys=False))


@dataclass(frozen=True)
class KalibrImu:
    """``imu0`` of a Kalibr ``imu.yaml``: its topic, rate (Hz) and noise densities."""

    rostopic: str
    update_rate_hz: float
    accelerometer_noise_density: float
    gyroscope_noise_density: float


def read_kalibr_imu(path: Path) -> KalibrImu:
    """The ``imu0`` entry of a Kalibr ``imu.yaml`` (DataFormatError naming a bad key)."""
    path = Path(path)
    imu = _get(_load(path), "imu0", path, "imu.yaml")
    topic = _get(imu, "rostopic", path, "imu0")
    if not isinstance(topic, str) or not topic:
        raise DataFormatError(f"imu0.rostopic: expected a topic name, got {topic!r}", path)
    vals = {}
    for key in ("update_rate", "accelerometer_noise_density", "gyroscope_noise_density"):
        v = _floats(_get(imu, key, path, "imu0"), 1, path, f"imu0.{key}")[0]
        if v <= 0:
            raise DataFormatError(f"imu0.{key}: must be > 0, got {v}", path)
        vals[key] = float(v)
    return KalibrImu(topic, vals["update_rate"], vals["accelerometer_noise_density"],
                     vals["gyroscope_noise_density"])
