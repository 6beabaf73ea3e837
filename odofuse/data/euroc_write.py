"""Write a :class:`Sequence` with cameras as an EuRoC ASL folder (``out/mav0``).

The inverse of :func:`odofuse.data.euroc.load_euroc`, for odofuse's own drives (the
synthetic one, a KITTI raw excerpt): other systems that read EuRoC (VINS-Fusion, OpenVINS,
Kimera) can then run on them, and the tests read a drive back through the EuRoC reader.

The body frame is the VI-Sensor IMU's (``IMU_FROM_SENSOR``), ``imu0`` sits at the body
origin (``T_BS`` the identity), each camera's ``T_BS`` comes from ``T_cam0_imu`` and the
baseline, and the truth is the drive's ground truth in a gravity-aligned world (its level
frame, attitude from ``oxts`` at the first frame). The images are copied as they are: with
``distortion`` the ``sensor.yaml`` states coefficients the images do not have (the reader
then rectifies them, which the tests check).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from odofuse.core.geometry import inv_T, make_T, rot_from_rpy
from odofuse.data.euroc import IMU_FROM_SENSOR, TRUTH
from odofuse.data.sequence import Sequence
from odofuse.errors import MissingDataError
from odofuse.io import euroc as eio

__all__ = ["write_euroc"]

T0_NS = 1_403_636_579_763_555_584
"""The first frame's stamp (ns) written by default: MH_01_easy's first camera stamp."""


def _upsample(t_s: np.ndarray, x: np.ndarray, per_frame: int) -> tuple[np.ndarray, np.ndarray]:
    """``per_frame`` samples per frame interval, linear between the frames' samples."""
    if per_frame == 1 or len(t_s) < 2:
        return t_s, x
    frac = np.arange(per_frame) / per_frame
    t = (t_s[:-1, None] + frac * np.diff(t_s)[:, None]).ravel()
    t = np.append(t, t_s[-1])
    return t, np.stack([np.interp(t, t_s, x[:, k]) for k in range(x.shape[1])], axis=1)


def write_euroc(seq: Sequence, out: Path, distortion: tuple[np.ndarray, np.ndarray] | None = None,
                imu_per_frame: int = 1, t0_ns: int = T0_NS) -> Path:
    """Write ``seq`` as ``out/mav0`` (``cam0``, ``cam1``, ``imu0`` and
    ``state_groundtruth_estimate0`` where the drive has them); returns ``out/mav0``.

    Parameters
    ----------
    distortion : ``(D0, D1)`` radial-tangential coefficients stated for cam0/cam1 (zero
        when None).
    imu_per_frame : IMU samples written per frame interval (linear between the drive's
        per-frame samples; 10 gives EuRoC's 200 Hz for a 20 Hz camera).
    t0_ns : the first frame's stamp.
    """
    from scipy.spatial.transform import Rotation

    frames, calib = seq.require_frames(), seq.require_calib()
    if calib.T_cam0_imu is None:
        raise MissingDataError(f"{seq.name}: no T_cam0_imu to write the cameras' T_BS")
    root = Path(out) / "mav0"
    t_ns = t0_ns + np.round(np.asarray(seq.t_s) * 1e9).astype(np.int64)
    rate = 1.0 / float(np.median(np.diff(seq.t_s))) if len(seq) > 1 else 20.0
    T_S_imu = make_T(IMU_FROM_SENSOR.T, np.zeros(3))  # body = imu0 = S
    T_c_i = np.asarray(calib.T_cam0_imu, float)
    T_B_cam0 = T_S_imu @ inv_T(T_c_i)
    T_cam0_cam1 = make_T(np.eye(3), np.array([calib.baseline_m, 0.0, 0.0]))
    D = distortion if distortion is not None else (np.zeros(4), np.zeros(4))
    for i, (T_B, paths) in enumerate(((T_B_cam0, frames.left_paths),
                                      (T_B_cam0 @ T_cam0_cam1, frames.right_paths))):
        cam = eio.EurocCamera(calib.K, np.asarray(D[i], float), calib.image_size_px, T_B, rate)
        eio.write_camera(root / f"cam{i}", cam, t_ns, paths, comment=f"{seq.name} cam{i}")
    if seq.imu is not None:
        t_imu, gyro = _upsample(np.asarray(seq.imu.t_s), seq.imu.gyro_radps, imu_per_frame)
        _, accel = _upsample(np.asarray(seq.imu.t_s), seq.imu.accel_mps2, imu_per_frame)
        eio.write_imu(root / "imu0", np.eye(4), rate * imu_per_frame,
                      t0_ns + np.round(t_imu * 1e9).astype(np.int64),
                      gyro @ IMU_FROM_SENSOR, accel @ IMU_FROM_SENSOR)
    gt = seq.ground_truth
    if gt is not None and gt.world == "cam0_first":
        T_A = np.eye(4)
        if seq.truth_level is not None:
            T_A = seq.truth_level.T_world_body[0]
        elif seq.oxts is not None:
            T_A[:3, :3] = rot_from_rpy(*seq.oxts.rpy_rad[0])[0]
        T_R_imu = T_A @ inv_T(T_c_i) @ gt.T_world_body @ T_c_i
        T_R_S = T_R_imu @ inv_T(T_S_imu)
        if seq.oxts is not None:
            v = np.asarray(seq.oxts.v_enu_mps, float)
        else:
            v = np.gradient(T_R_S[:, :3, 3], seq.t_s, axis=0)
        q = Rotation.from_matrix(T_R_S[:, :3, :3]).as_quat()[:, [3, 0, 1, 2]]
        eio.write_truth(root / TRUTH, eio.EurocTruth(
            t0_ns + np.round(np.asarray(gt.t_s) * 1e9).astype(np.int64), T_R_S[:, :3, 3], q, v))
    return root
