"""EuRoC MAV loader: an ASL folder (``<sequence>/mav0``) -> :class:`Sequence`.

The files are read by :mod:`odofuse.io.euroc`. A :class:`Sequence` holds one record per
frame (KITTI raw's layout); EuRoC's streams run at their own rates (cameras 20 Hz, IMU
200 Hz, truth 200 Hz), so:

- the frame clock is cam0's stamps, cam1 paired by nearest stamp
  (:func:`odofuse.core.timing.associate`; the VI-Sensor triggers both cameras together);
  frames outside the ground truth's time span are left out (on some sequences the truth
  starts seconds after the cameras), and so is a frame with no IMU sample within half a
  camera interval;
- each frame's IMU sample is the mean of the IMU samples within half a frame interval of
  it (half the interval of the selected frames, so ``dataset.step`` > 1 still covers every
  sample): the Sequence carries one sample per frame, and a mean does not alias the
  rotors' vibration into it as one picked sample would;
- the samples are turned from the VI-Sensor IMU's axes (x up, y right, z forward as it is
  mounted) into odofuse's IMU axes (x forward, y left, z up) by the fixed rotation
  :data:`IMU_FROM_SENSOR`; ``T_cam0_imu`` is ``inv(T_BS cam0) @ T_BS imu0`` with that
  rotation;
- the truth (``state_groundtruth_estimate0``: ``T_RS``, S its sensor, placed in the body
  by its ``sensor.yaml``'s ``T_BS``, the identity where there is none) is interpolated to
  the frame times (:func:`odofuse.core.geometry.interpolate_poses`) and becomes
  ``T_cam0first_cam0``. Its world R is gravity-aligned (z up), so it also gives
  ``truth_level`` (``T_level_imu``: R's axes, origin at the first frame's IMU) and
  ``oxts`` (attitude and the recorded velocity, which ``imu.init_source=ground_truth``
  starts from: there is no GPS).

Calibration: each camera's ``sensor.yaml`` (``T_cam1_cam0 = inv(T_BS cam1) @ T_BS cam0``);
an unrectified pair (EuRoC's always is) is rectified with OpenCV
(:func:`odofuse.vision.rectify.rectify_stereo`) and each image remapped as it is read. The
platform is ``"mav"``: the fusion step turns the car-only constraints off.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from odofuse.core.geometry import interpolate_poses, inv_T, make_T, rpy_from_rot
from odofuse.core.timing import associate
from odofuse.core.types import ImuSamples, StereoCalib, Trajectory
from odofuse.data.sequence import OxtsExtra, Sequence, StereoFrames
from odofuse.errors import ConfigError, DataFormatError, MissingDataError
from odofuse.io import euroc as eio
from odofuse.io.kalibr import KalibrStereo

__all__ = ["IMU_FROM_SENSOR", "EurocImageReader", "asl_root", "euroc_contents", "load_euroc"]

IMU_FROM_SENSOR = np.array([[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]])
"""``R_imu_S``: odofuse's IMU axes (x forward, y left, z up) from the VI-Sensor IMU's
(x up, y right, z forward along the cameras' optical axes). Its own inverse."""

TRUTH = "state_groundtruth_estimate0"


def asl_root(path: Path) -> Path:
    """The ``mav0`` folder of ``path`` (a sequence folder holding ``mav0``, or ``mav0``).

    Raises
    ------
    ConfigError
        Naming ``dataset.path`` when it is not there or holds no ``mav0/cam0``.
    """
    from odofuse.io.listing import holds, nearest_listing

    path = Path(path)
    if not path.is_dir():
        near = nearest_listing(path)
        raise ConfigError(f"dataset.path: {path} is not a folder" + (f" ({near})" if near
                                                                      else ""))
    for root in (path / "mav0", path):
        if (root / "cam0").is_dir() or (root / "imu0").is_dir():
            return root
    raise ConfigError(f"dataset.path: no EuRoC ASL folder at {path} (looked for "
                      f"{path / 'mav0' / 'cam0'}); {path} {holds(path)}")


class EurocImageReader:
    """``path -> (H, W) uint8`` of :class:`StereoFrames`: the PNG, remapped by the
    rectification (``odofuse.vision.rectify.Rectification``) where there is one; the
    camera is the one whose folder (``cam0``/``cam1``) holds the file."""

    def __init__(self, rectify: Any = None) -> None:
        self.rectify = rectify

    def __call__(self, path: Path) -> np.ndarray:
        from odofuse.vision.image_io import read_gray

        img = read_gray(path)
        if self.rectify is None:
            return img
        return self.rectify.apply(1 if Path(path).parent.parent.name == "cam1" else 0, img)


def _tol_s(t_s: np.ndarray) -> float:
    d = np.diff(t_s)
    return 0.5 * float(np.median(d)) if len(d) and np.median(d) > 0 else 0.025


def _window_means(t_imu_s: np.ndarray, x: np.ndarray, t_s: np.ndarray,
                  half_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) mean of ``x`` over the samples within ``half_s`` of each ``t_s``, and the (N,)
    count of those samples."""
    lo = np.searchsorted(t_imu_s, t_s - half_s - 1e-9, side="left")
    hi = np.searchsorted(t_imu_s, t_s + half_s + 1e-9, side="right")
    csum = np.vstack([np.zeros((1, x.shape[1])), np.cumsum(x, axis=0)])
    n = hi - lo
    return (csum[hi] - csum[lo]) / np.maximum(n, 1)[:, None], n


def _calibration(root: Path, T_B_imu: np.ndarray) -> tuple[StereoCalib, Any, tuple[int, int]]:
    """``(rectified calibration, rectification or None, image size)`` of cam0/cam1."""
    cams = [eio.read_camera(root / f"cam{i}" / "sensor.yaml") for i in (0, 1)]
    where = root / "cam1" / "sensor.yaml"
    if cams[0].size_px != cams[1].size_px:
        raise DataFormatError(f"resolution {cams[1].size_px} differs from cam0's "
                              f"{cams[0].size_px}", where)
    T10 = inv_T(cams[1].T_B_S) @ cams[0].T_B_S
    if -float(T10[0, 3]) <= 0:
        raise DataFormatError(f"T_BS: cam1 is not to the right of cam0 (x offset "
                              f"{-float(T10[0, 3]):.4f} m in cam1)", where)
    T_cam0_imu = inv_T(cams[0].T_B_S) @ T_B_imu
    pair = KalibrStereo(cams[0].K, cams[0].D, cams[1].K, cams[1].D, cams[0].size_px, T10,
                        T_cam0_imu)
    if not pair.problems():
        return StereoCalib(K=pair.K0, baseline_m=-float(T10[0, 3]), image_size_px=pair.size_px,
                           T_cam0_imu=T_cam0_imu), None, pair.size_px
    from odofuse.vision.rectify import rectify_stereo

    rect = rectify_stereo(pair.K0, pair.D0, pair.K1, pair.D1, pair.size_px, T10, T_cam0_imu)
    return rect.calib, rect, pair.size_px


def _truth_poses(root: Path) -> tuple[eio.EurocTruth, np.ndarray] | None:
    """The truth records and ``T_R_B`` (N, 4, 4) of the body, or None without the folder."""
    from scipy.spatial.transform import Rotation

    folder = root / TRUTH
    if not (folder / "data.csv").is_file():
        return None
    tr = eio.read_truth_csv(folder)
    T_B_S = eio.read_T_BS(folder / "sensor.yaml") if (folder / "sensor.yaml").is_file() \
        else np.eye(4)
    T = make_T(Rotation.from_quat(tr.q_wxyz[:, [1, 2, 3, 0]]).as_matrix(), tr.p_R_m)
    return tr, T @ inv_T(T_B_S)


def load_euroc(path: Path, first: int = 0, last: int | None = None,
               step: int = 1) -> Sequence:
    """The :class:`Sequence` of an EuRoC ASL folder (see the module docstring).

    Parameters
    ----------
    path : the sequence folder (``MH_01_easy``, holding ``mav0``) or ``mav0`` itself.
    first, last, step : selection over the frame clock (``last`` inclusive).

    Raises
    ------
    DataFormatError
        Naming the file (and line) that is missing or malformed.
    MissingDataError
        When no frame is left (no cam1 stamp, IMU sample or truth near any cam0 stamp).
    """
    from odofuse.data.loaders.common import Fingerprint, select_frames

    root = asl_root(Path(path))
    fp = Fingerprint()
    t0_all, left = eio.read_image_list(root / "cam0")
    t1_all, right = eio.read_image_list(root / "cam1")
    il, ir = associate(t0_all * 1e-9, t1_all * 1e-9, _tol_s(t0_all * 1e-9))
    clock_ns = t0_all[il]
    ok = np.ones(len(clock_ns), bool)
    imu_dir = root / "imu0"
    imu = None
    T_B_imuS = np.eye(4)
    if (imu_dir / "data.csv").is_file():
        T_B_imuS = eio.read_T_BS(imu_dir / "sensor.yaml")
        imu = eio.read_imu_csv(imu_dir)
        _, n = _window_means((imu[0] - clock_ns[0]) * 1e-9, imu[1],
                             (clock_ns - clock_ns[0]) * 1e-9, _tol_s(clock_ns * 1e-9))
        ok &= n > 0
        fp.files([imu_dir / "sensor.yaml", imu_dir / "data.csv"])
    truth = _truth_poses(root)
    if truth is not None:
        ok &= (clock_ns >= truth[0].t_ns[0]) & (clock_ns <= truth[0].t_ns[-1])
        fp.files([p for p in (root / TRUTH / "sensor.yaml", root / TRUTH / "data.csv")
                  if p.is_file()])
    keep = np.flatnonzero(ok)
    if len(keep) == 0:
        raise MissingDataError(f"{root}: no cam0 frame has a cam1 image, an IMU sample and "
                               "ground truth at its time")
    idx = select_frames(len(keep), first, last, step, f"{root} ({len(keep)} frames)")
    sel = keep[idx]
    t0_ns = int(clock_ns[sel[0]])
    t_s = (clock_ns[sel] - t0_ns).astype(float) * 1e-9
    T_S_imu = make_T(IMU_FROM_SENSOR.T, np.zeros(3))
    T_B_imu = T_B_imuS @ T_S_imu
    calib, rect, _ = _calibration(root, T_B_imu)
    fp.files([root / f"cam{i}" / f for i in (0, 1) for f in ("sensor.yaml", "data.csv")])
    lpaths = tuple(left[il[i]] for i in sel)
    rpaths = tuple(right[ir[i]] for i in sel)
    fp.files(list(lpaths) + list(rpaths))
    frames = StereoFrames(lpaths, rpaths, EurocImageReader(rect))
    samples = None
    if imu is not None:
        t_imu = (imu[0] - t0_ns).astype(float) * 1e-9
        half = _tol_s(t_s) if len(t_s) > 1 else _tol_s(clock_ns * 1e-9)
        gyro, _ = _window_means(t_imu, imu[1], t_s, half)
        accel, _ = _window_means(t_imu, imu[2], t_s, half)
        samples = ImuSamples(t_s, accel @ IMU_FROM_SENSOR.T, gyro @ IMU_FROM_SENSOR.T)
    gt = level = extra = None
    if truth is not None:
        tr, T_R_B = truth
        t_tr = (tr.t_ns - t0_ns).astype(float) * 1e-9
        T_R_imu = T_R_B @ T_B_imu
        T_w = interpolate_poses(t_tr, T_R_imu, t_s) if len(t_tr) > 1 else \
            np.repeat(T_R_imu, len(t_s), axis=0)
        T_c_i = np.asarray(calib.T_cam0_imu)
        gt = Trajectory(t_s, T_c_i @ (inv_T(T_w[0]) @ T_w) @ inv_T(T_c_i), "cam0_first", "cam0")
        T_lvl = T_w.copy()
        T_lvl[:, :3, 3] -= T_w[0, :3, 3]
        level = Trajectory(t_s, T_lvl, "level", "imu")
        v = np.stack([np.interp(t_s, t_tr, tr.v_R_mps[:, k]) for k in range(3)], axis=1)
        extra = OxtsExtra(rpy_rad=rpy_from_rot(T_w[:, :3, :3]), v_enu_mps=v)
    fp.data({"loader": "euroc", "frames": sel.tolist()})
    name = root.parent.name if root.name == "mav0" else root.name
    n_before = int(np.sum(clock_ns < clock_ns[keep[0]]))
    return Sequence(name=f"euroc/{name}", t_s=t_s, frames=frames, calib=calib, imu=samples,
                    ground_truth=gt, oxts=extra, fingerprint=fp.hexdigest(),
                    source=f"{root} frames {idx[0]}..{idx[-1]} step {step} ({n_before} cam0 "
                    "frames before the first with truth and IMU left out)",
                    t0_unix_s=t0_ns * 1e-9, platform="mav", truth_level=level,
                    # the rates are window means centred on each frame: the rate there
                    imu_rates="instantaneous" if samples is not None else None)


def euroc_contents(path: Path) -> Any:
    """:class:`~odofuse.data.loaders.DatasetContents` of an ASL folder from its files
    (nothing is read); EuRoC records no GPS, so ``imu_gps`` is False and ``imu`` says
    whether ``imu0`` is there."""
    from odofuse.data.loaders import DatasetContents

    root = asl_root(Path(path))
    missing = {}
    cams = [root / f"cam{i}" / f for i in (0, 1) for f in ("data.csv", "sensor.yaml")]
    images = all(p.is_file() for p in cams)
    if not images:
        missing["images"] = "no " + ", ".join(str(p) for p in cams if not p.is_file())
    imu = (root / "imu0" / "data.csv").is_file()
    if not imu:
        missing["imu"] = f"no {root / 'imu0' / 'data.csv'}"
    missing["imu_gps"] = (f"EuRoC records no GPS (IMU: {'imu0' if imu else 'none'}; "
                          "the IMU starts from imu.init_source=ground_truth or rest)")
    truth = (root / TRUTH / "data.csv").is_file()
    if not truth:
        missing["ground_truth"] = f"no {root / TRUTH / 'data.csv'}"
    missing["speed"] = "EuRoC records no vehicle speed"
    return DatasetContents(images, False, truth, missing, speed=False, imu=imu)
