"""Calibration errors of the synthetic drive: only the written calibration carries them."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from odofuse.core.geometry import inv_T, so3_log
from odofuse.data.loaders import load_synthetic
from odofuse.errors import ConfigError
from odofuse.io import kitti
from odofuse.sim.drive import CAMERA_POSES_FILE, generate_drive, synthetic_scene
from odofuse.sim.params import CalibErrors, CameraRig, SyntheticParams
from odofuse.sim.sensors import synthetic_T_cam0_imu
from tests.data.conftest import TINY

SMALL = TINY.with_parts(route={"n_frames": 4})
CAM = SMALL.camera
DATE = SMALL.geo.date
ERRORS: dict[str, Any] = {"baseline_pct": 0.3, "principal_px": 1.0, "cam_imu_deg": 0.1}


def _files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*"))
            if p.is_file()}


@pytest.fixture(scope="module")
def drives(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """The small drive of seed 5 without and with :data:`ERRORS`."""
    root = tmp_path_factory.mktemp("calib_error")
    generate_drive(root / "exact", SMALL, np.random.default_rng(5))
    generate_drive(root / "off", SMALL.with_parts(calib_error=ERRORS), np.random.default_rng(5))
    return root / "exact", root / "off"


def test_written_calibration_carries_exactly_the_stated_errors(drives: tuple[Path, ...]) -> None:
    exact = kitti.read_raw_calib(drives[0] / DATE)
    off = kitti.read_raw_calib(drives[1] / DATE)
    assert exact.T_cam0_imu is not None and off.T_cam0_imu is not None
    assert exact.baseline_m == pytest.approx(CAM.baseline_m, rel=1e-12)
    np.testing.assert_allclose(exact.K, CAM.K, atol=1e-12)
    np.testing.assert_allclose(exact.T_cam0_imu, synthetic_T_cam0_imu(), atol=1e-12)
    assert off.baseline_m == pytest.approx(CAM.baseline_m * 1.003, rel=1e-12)
    dK = off.K - CAM.K  # cx and cy +1 px, fx, fy as they are
    np.testing.assert_allclose(dK, np.array([[0, 0, 1.0], [0, 0, 1.0], [0, 0, 0]]), atol=1e-9)
    cam1 = kitti.read_cam_to_cam(drives[1] / DATE / "calib_cam_to_cam.txt").P_rect_01
    np.testing.assert_allclose(cam1[:2, 2], [CAM.cx_px + 1.0, CAM.cy_px + 1.0], atol=1e-9)
    T_imu_cam, T_imu_cam_off = inv_T(synthetic_T_cam0_imu()), inv_T(off.T_cam0_imu)
    # the camera yawed by +0.1 deg about the IMU's z, its centre where it was
    turn = so3_log(T_imu_cam_off[:3, :3] @ T_imu_cam[:3, :3].T)
    np.testing.assert_allclose(turn, [0.0, 0.0, np.radians(0.1)], atol=1e-12)
    np.testing.assert_allclose(T_imu_cam_off[:3, 3], T_imu_cam[:3, 3], atol=1e-12)


def test_only_the_calibration_files_differ(drives: tuple[Path, ...]) -> None:
    """Images, OXTS, timestamps, wheel speed and the IMU-velodyne calibration are the bytes
    of the exact drive."""
    exact, off = (_files(d) for d in drives)
    calib = {f"{DATE}/calib_{n}.txt" for n in ("cam_to_cam", "velo_to_cam")}
    assert all(exact[k] != off[k] for k in calib)
    poses = [k for k in off if k.endswith(CAMERA_POSES_FILE)]
    assert len(poses) == 1 and poses[0] not in exact
    assert sum(k.endswith(".png") for k in exact) == 8
    assert {k: v for k, v in off.items() if k not in calib and k not in poses} == \
        {k: v for k, v in exact.items() if k not in calib}


def test_ground_truth_uses_the_true_calibration(tmp_path: Path) -> None:
    """A 2 deg camera-IMU error leaves the loaded ground truth on the true cam0 poses (it
    would be off through the written ``T_cam0_imu``), while ``calib`` states the error."""
    params = TINY.with_parts(route={"n_frames": 20}, calib_error={"cam_imu_deg": 2.0})
    seq = load_synthetic(tmp_path, params, 11)
    T = synthetic_scene(params, np.random.default_rng(11)).T_level_cam0
    assert seq.ground_truth is not None
    np.testing.assert_allclose(seq.ground_truth.T_world_body, inv_T(T[0]) @ T, atol=1e-6)
    assert seq.calib is not None and seq.calib.T_cam0_imu is not None
    turn = so3_log(seq.calib.T_cam0_imu[:3, :3] @ synthetic_T_cam0_imu()[:3, :3].T)
    assert np.linalg.norm(turn) == pytest.approx(np.radians(2.0), rel=1e-9)


@pytest.mark.parametrize(("field", "value"), [
    ("baseline_pct", 5.5),
    ("baseline_pct", float("nan")),
    ("principal_px", -21.0),
    ("principal_px", float("inf")),
    ("cam_imu_deg", 6.0),
])
def test_out_of_range_calibration_errors_name_the_key(field: str, value: Any) -> None:
    """An out-of-range calibration error raises ConfigError naming its full key."""
    with pytest.raises(ConfigError, match=rf"dataset\.synthetic\.calib_error\.{field}: must"):
        SMALL.with_parts(calib_error={field: value})


def test_calibration_errors_at_their_bounds_are_accepted() -> None:
    p = SyntheticParams(camera=CameraRig(render_images=False),
                        calib_error=CalibErrors(baseline_pct=-5.0, principal_px=20.0,
                                                cam_imu_deg=-5.0))
    assert (p.calib_error.baseline_pct, p.calib_error.cam_imu_deg) == (-5.0, -5.0)
