"""The stereo calibration of a bag: ``CameraInfo`` and ``/tf_static``, else Kalibr's
``camchain.yaml`` (an unrectified pinhole-radtan pair is rectified with OpenCV)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from odofuse.core.geometry import inv_T
from odofuse.core.types import StereoCalib
from odofuse.errors import DataFormatError
from odofuse.io import rosbag_read as rb

__all__ = ["bag_calibration", "static_chain"]


def static_chain(tfs: dict[tuple[str, str], np.ndarray], a: str,
                 b: str) -> np.ndarray | None:
    """``T_a_b`` through the static transforms (either direction), or None."""
    edges: dict[str, list[tuple[str, np.ndarray]]] = {}
    for (p, c), T in tfs.items():
        edges.setdefault(p, []).append((c, T))
        edges.setdefault(c, []).append((p, inv_T(T)))
    seen, todo = {a}, [(a, np.eye(4))]
    while todo:
        node, T = todo.pop(0)
        if node == b:
            return T
        for nxt, T_n in edges.get(node, []):
            if nxt not in seen:
                seen.add(nxt)
                todo.append((nxt, T @ T_n))
    return None


def bag_calibration(reader: Any, present: dict[str, str], where: Path, imu_frame: str,
                    cam_frame: str, size: tuple[int, int],
                    kalibr: Mapping[str, Any]) -> tuple[StereoCalib | None, Any]:
    """``(stereo calibration, rectification or None)``: CameraInfo + ``/tf_static``, else
    Kalibr's camchain (an unrectified pinhole-radtan pair is rectified with OpenCV)."""
    from odofuse.io.kitti import stereo_calib_from_projections

    camchain = kalibr.get("camchain") if kalibr else None
    T_cam0_imu = None
    if imu_frame and cam_frame:
        T_cam0_imu = static_chain(rb.read_static_transforms(reader, where), cam_frame, imu_frame)
    if "left_info" in present and "right_info" in present:
        P0, size0, _ = rb.read_camera_info(reader, present["left_info"], where)
        P1, _, _ = rb.read_camera_info(reader, present["right_info"], where)
        if T_cam0_imu is None and camchain:
            from odofuse.io.kalibr import read_camchain_pair

            T_cam0_imu = read_camchain_pair(Path(camchain)).T_cam0_imu
        return stereo_calib_from_projections(P0, P1, size0 if size0[0] > 0 else size,
                                             T_cam0_imu), None
    if not camchain:
        return None, None
    from odofuse.io.kalibr import read_camchain_pair

    pair = read_camchain_pair(Path(camchain))
    if pair.size_px != size:
        raise DataFormatError(f"camchain resolution {pair.size_px} but the bag's images "
                              f"are {size}", camchain)
    if T_cam0_imu is None:
        T_cam0_imu = pair.T_cam0_imu  # the bag's /tf_static wins, Kalibr where it has none
    if not pair.problems():
        return StereoCalib(K=pair.K0, baseline_m=-float(pair.T_cam1_cam0[0, 3]),
                           image_size_px=pair.size_px, T_cam0_imu=T_cam0_imu), None
    from odofuse.vision.rectify import rectify_stereo

    rect = rectify_stereo(pair.K0, pair.D0, pair.K1, pair.D1, pair.size_px, pair.T_cam1_cam0,
                          T_cam0_imu)
    return rect.calib, rect
