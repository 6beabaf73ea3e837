"""Stereo rectification: the remap tables send rectified pixels to where the unrectified,
distorted cameras see the same 3-D point."""

from __future__ import annotations

import cv2
import numpy as np

from odofuse.vision.image_decode import gray_from_compressed, gray_from_raw
from odofuse.vision.rectify import rectify_stereo

K = np.array([[450.0, 0.0, 370.0], [0.0, 452.0, 245.0], [0.0, 0.0, 1.0]])
D = np.array([-0.28, 0.07, 2e-4, 1e-5])
SIZE = (752, 480)


def _T10() -> np.ndarray:
    """cam0 in cam1: cam1 11 cm to the right, turned 1 deg about y and 0.5 deg about x."""
    from scipy.spatial.transform import Rotation

    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("yx", [1.0, 0.5], degrees=True).as_matrix()
    T[:3, 3] = [-0.11, 0.002, 0.001]
    return T


def _project(X: np.ndarray, D_: np.ndarray) -> np.ndarray:
    pts, _ = cv2.projectPoints(X.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), K, D_)
    return pts.reshape(-1, 2)


def test_maps_send_rectified_pixels_to_the_unrectified_views() -> None:
    T10 = _T10()
    rect = rectify_stereo(K, D, K, D, SIZE, T10, np.eye(4))
    R0 = rect.calib.T_cam0_imu[:3, :3]  # T_cam0_imu = I: the rectifying rotation of cam0
    Kr, b = rect.calib.K, rect.calib.baseline_m
    assert abs(b - np.linalg.norm(T10[:3, 3])) < 1e-9
    u, v = np.meshgrid(np.arange(200, 560, 40), np.arange(120, 380, 40))
    uv1 = np.stack([u.ravel(), v.ravel(), np.ones(u.size)], axis=1)
    rays = uv1 @ np.linalg.inv(Kr).T
    for Z in (4.0, 15.0):
        # left: rectified pixel -> point in rectified cam0 -> cam0 -> distorted pixel
        X0 = (rays * Z) @ R0  # R0.T applied to each row
        want = _project(X0, D)
        mx, my = rect.maps[0]
        got = np.stack([mx[v.ravel(), u.ravel()], my[v.ravel(), u.ravel()]], axis=1)
        np.testing.assert_allclose(got, want, atol=0.02)
        # right: a rectified cam1 pixel is the same row, seen from b metres to the right
        Xr0 = rays * Z + np.array([b, 0.0, 0.0])
        X1 = (Xr0 @ R0) @ T10[:3, :3].T + T10[:3, 3]
        want = _project(X1, D)
        mx, my = rect.maps[1]
        got = np.stack([mx[v.ravel(), u.ravel()], my[v.ravel(), u.ravel()]], axis=1)
        np.testing.assert_allclose(got, want, atol=0.02)


def test_apply_remaps_and_decoders_agree() -> None:
    rng = np.random.default_rng(3)
    img = rng.integers(0, 255, (SIZE[1], SIZE[0]), dtype=np.uint8)
    rect = rectify_stereo(K, np.zeros(4), K, np.zeros(4), SIZE, _T10(), None)
    out = rect.apply(1, img)
    assert out.shape == img.shape and out.dtype == np.uint8
    assert rect.calib.T_cam0_imu is None
    ok, png = cv2.imencode(".png", img)
    np.testing.assert_array_equal(gray_from_compressed(png.ravel(), "x"), img)
    np.testing.assert_array_equal(gray_from_raw(img.ravel(), SIZE[1], SIZE[0], SIZE[0],
                                                "mono8", "x"), img)
