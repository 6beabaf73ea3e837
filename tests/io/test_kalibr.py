"""Kalibr camchain.yaml / imu.yaml: a rectified pair reads back; bad files name the key."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from odofuse.core.types import StereoCalib
from odofuse.errors import DataFormatError
from odofuse.io.kalibr import read_camchain, read_kalibr_imu, write_camchain

T_CAM_IMU = np.array([[0.0, -1.0, 0.0, 0.05], [0.0, 0.0, -1.0, -0.02],
                      [1.0, 0.0, 0.0, -0.1], [0.0, 0.0, 0.0, 1.0]])
CALIB = StereoCalib(K=np.array([[458.6, 0, 367.2], [0, 457.3, 248.4], [0, 0, 1]]),
                    baseline_m=0.11, image_size_px=(752, 480), T_cam0_imu=T_CAM_IMU)


def _chain(tmp_path: Path) -> tuple[Path, dict]:
    path = tmp_path / "camchain.yaml"
    write_camchain(path, CALIB)
    return path, yaml.safe_load(path.read_text())


def test_round_trip(tmp_path: Path) -> None:
    path, doc = _chain(tmp_path)
    assert doc["cam0"]["intrinsics"] == [458.6, 457.3, 367.2, 248.4]
    assert doc["cam1"]["T_cn_cnm1"][0][3] == -0.11
    got = read_camchain(path)
    np.testing.assert_array_equal(got.K, CALIB.K)
    assert got.baseline_m == 0.11 and got.image_size_px == (752, 480)
    np.testing.assert_array_equal(got.T_cam0_imu, T_CAM_IMU)


@pytest.mark.parametrize(("edit", "match"), [
    (lambda d: d.pop("cam1"), "camchain.cam1: missing"),
    (lambda d: d["cam0"].pop("intrinsics"), "cam0.intrinsics: missing"),
    (lambda d: d["cam0"].update(intrinsics=[1, 2, 3]), "cam0.intrinsics: expected 4"),
    (lambda d: d["cam0"].update(distortion_coeffs=[-0.28, 0.07, 0.0, 0.0]),
     "not a rectified pair: distortion_coeffs .* are not zero"),
    (lambda d: d["cam0"].update(distortion_model="equidistant",
                                distortion_coeffs=[0.1, 0.0, 0.0, 0.0]),
     "cam0.distortion_model: 'equidistant'"),
    (lambda d: d["cam1"].update(camera_model="omni"), "cam1.camera_model: 'omni'"),
    (lambda d: d["cam1"].update(intrinsics=[458.0, 457.3, 367.2, 248.4]),
     "cam0/cam1 intrinsics differ"),
    (lambda d: d["cam1"]["T_cn_cnm1"][1].__setitem__(3, 0.01), "rotated or offset"),
    (lambda d: d["cam1"]["T_cn_cnm1"][0].__setitem__(3, 0.11), "not to the right"),
    (lambda d: d["cam0"]["T_cam_imu"][0].__setitem__(0, 2.0), "cam0.T_cam_imu: not a rigid"),
    (lambda d: d["cam0"].update(resolution=[752.5, 480]), "cam0.resolution"),
])
def test_malformed_camchain(tmp_path: Path, edit, match: str) -> None:
    path, doc = _chain(tmp_path)
    edit(doc)
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(DataFormatError, match=match) as err:
        read_camchain(path)
    assert str(path) in str(err.value)


def test_not_yaml_and_missing(tmp_path: Path) -> None:
    bad = tmp_path / "camchain.yaml"
    bad.write_text("cam0: [unclosed\n")
    with pytest.raises(DataFormatError, match="not valid YAML"):
        read_camchain(bad)
    with pytest.raises(DataFormatError, match="no such Kalibr file"):
        read_camchain(tmp_path / "none.yaml")


def test_imu_yaml(tmp_path: Path) -> None:
    path = tmp_path / "imu.yaml"
    doc = {"imu0": {"rostopic": "/imu0", "update_rate": 200.0,
                    "accelerometer_noise_density": 0.0028, "gyroscope_noise_density": 1.6e-4,
                    "accelerometer_random_walk": 4e-4, "gyroscope_random_walk": 2e-5}}
    path.write_text(yaml.safe_dump(doc))
    imu = read_kalibr_imu(path)
    assert (imu.rostopic, imu.update_rate_hz) == ("/imu0", 200.0)
    doc["imu0"]["update_rate"] = -1
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(DataFormatError, match="imu0.update_rate: must be > 0"):
        read_kalibr_imu(path)
    doc["imu0"].pop("rostopic")
    path.write_text(yaml.safe_dump(doc))
    with pytest.raises(DataFormatError, match="imu0.rostopic: missing"):
        read_kalibr_imu(path)
