"""Stereo rectification of a calibrated, unrectified camera pair (OpenCV ``stereoRectify``).

Used for Kalibr calibrations (``odofuse.io.kalibr``) of pinhole-radtan cameras: the pair is
rectified once (zero ``alpha``: only valid pixels), and each image is remapped when read.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from odofuse.core.types import StereoCalib
from odofuse.io.kitti import stereo_calib_from_projections

__all__ = ["Rectification", "rectify_stereo"]


@dataclass(frozen=True)
class Rectification:
    """The rectified calibration and the remap tables of each camera.

    Attributes
    ----------
    calib : rectified :class:`StereoCalib` (``T_cam0_imu`` in the rectified cam0).
    maps : ``((map_x, map_y) of cam0, (map_x, map_y) of cam1)``, float32 (H, W) each.
    """

    calib: StereoCalib
    maps: tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]

    def apply(self, cam: int, img: np.ndarray) -> np.ndarray:
        """The rectified image of camera ``cam`` (0 or 1)."""
        mx, my = self.maps[cam]
        return cv2.remap(img, mx, my, cv2.INTER_LINEAR)


def rectify_stereo(K0: np.ndarray, D0: np.ndarray, K1: np.ndarray, D1: np.ndarray,
                   size_px: tuple[int, int], T_cam1_cam0: np.ndarray,
                   T_cam0_imu: np.ndarray | None) -> Rectification:
    """Rectify a pinhole pair with radtan distortion ``[k1, k2, p1, p2]``.

    Parameters
    ----------
    K0, K1 : (3, 3) intrinsics. D0, D1 : distortion coefficients (OpenCV order).
    size_px : (width, height). T_cam1_cam0 : (4, 4) pose of cam0 in cam1 (Kalibr's
    ``T_cn_cnm1``). T_cam0_imu : (4, 4) pose of the IMU in the unrectified cam0, or None.
    """
    R, t = T_cam1_cam0[:3, :3], T_cam1_cam0[:3, 3]
    R0, R1, P0, P1, _, _, _ = cv2.stereoRectify(
        np.asarray(K0, float), np.asarray(D0, float), np.asarray(K1, float),
        np.asarray(D1, float), tuple(int(v) for v in size_px), np.asarray(R, float),
        np.asarray(t, float).reshape(3, 1), flags=cv2.CALIB_ZERO_DISPARITY, alpha=0.0)
    maps = tuple(cv2.initUndistortRectifyMap(np.asarray(K, float), np.asarray(D, float), Rr, P,
                                             tuple(int(v) for v in size_px), cv2.CV_32FC1)
                 for K, D, Rr, P in ((K0, D0, R0, P0), (K1, D1, R1, P1)))
    T_rect0_imu = None
    if T_cam0_imu is not None:
        T_rect0_cam0 = np.eye(4)
        T_rect0_cam0[:3, :3] = R0
        T_rect0_imu = T_rect0_cam0 @ np.asarray(T_cam0_imu, float)
    calib = stereo_calib_from_projections(P0, P1, size_px, T_rect0_imu)
    return Rectification(calib, (maps[0], maps[1]))
