"""EuRoC ASL files: ``sensor.yaml`` as EuRoC writes it, the ``data.csv`` of each sensor, and
the errors on malformed input (each names the file, and the line where there is one)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from odofuse.errors import DataFormatError
from odofuse.io import euroc as eio

# MH_01_easy/mav0/cam0/sensor.yaml as EuRoC ships it (OpenCV's %YAML:1.0 line, comments)
CAM0_YAML = """%YAML:1.0
# General sensor definitions.
sensor_type: camera
comment: VI-Sensor cam0 (MT9M034)

# Sensor extrinsics wrt. the body-frame.
T_BS:
  cols: 4
  rows: 4
  data: [0.0148655429818, -0.999880929698, 0.00414029679422, -0.0216401454975,
         0.999557249008, 0.0149672133247, 0.025715529948, -0.064676986768,
        -0.0257744366974, 0.00375618835797, 0.999660727178, 0.00981073058949,
         0.0, 0.0, 0.0, 1.0]

# Camera specific definitions.
rate_hz: 20
resolution: [752, 480]
camera_model: pinhole
intrinsics: [458.654, 457.296, 367.215, 248.375] #fu, fv, cu, cv
distortion_model: radial-tangential
distortion_coefficients: [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05]
"""

IMU_CSV = (eio.IMU_HEADER + "\r\n"
           "1403636579758555392,-0.0991347,0.1403244,0.0272271,8.1476917,-0.3759215,-2.4026292\r\n"
           "1403636579763555584,-0.0998328,0.1452113,0.0286234,8.0333334,-0.4004406,-2.4312317\r\n"
           "\r\n")


def _write(path: Path, text: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_euroc_camera_yaml_is_read(tmp_path: Path) -> None:
    cam = eio.read_camera(_write(tmp_path / "cam0" / "sensor.yaml", CAM0_YAML))
    np.testing.assert_array_equal(cam.K, [[458.654, 0, 367.215], [0, 457.296, 248.375],
                                          [0, 0, 1]])
    np.testing.assert_array_equal(cam.D, [-0.28340811, 0.07395907, 0.00019359, 1.76187114e-05])
    assert cam.size_px == (752, 480) and cam.rate_hz == 20.0
    assert cam.T_B_S[0, 1] == -0.999880929698 and cam.T_B_S[1, 3] == -0.064676986768
    np.testing.assert_array_equal(cam.T_B_S[3], [0, 0, 0, 1])


def test_written_camera_reads_back(tmp_path: Path) -> None:
    cam = eio.read_camera(_write(tmp_path / "a" / "sensor.yaml", CAM0_YAML))
    png = _write(tmp_path / "x.png", "not read")
    eio.write_camera(tmp_path / "cam1", cam, [5, 7], [png, png])
    back = eio.read_camera(tmp_path / "cam1" / "sensor.yaml")
    for a, b in ((back.K, cam.K), (back.D, cam.D), (back.T_B_S, cam.T_B_S)):
        np.testing.assert_array_equal(a, b)
    t_ns, paths = eio.read_image_list(tmp_path / "cam1")
    assert t_ns.tolist() == [5, 7] and [p.name for p in paths] == ["5.png", "7.png"]


def test_imu_csv_with_crlf_lines(tmp_path: Path) -> None:
    t_ns, gyro, accel = eio.read_imu_csv(_write(tmp_path / "imu0" / "data.csv", IMU_CSV).parent)
    assert t_ns.dtype == np.int64 and t_ns.tolist() == [1403636579758555392,
                                                         1403636579763555584]
    np.testing.assert_array_equal(gyro[1], [-0.0998328, 0.1452113, 0.0286234])
    np.testing.assert_array_equal(accel[0], [8.1476917, -0.3759215, -2.4026292])


def test_truth_csv_round_trip(tmp_path: Path) -> None:
    q = np.array([[0.534108, -0.153029, -0.827383, -0.082152], [1.0, 0.0, 0.0, 0.0]])
    q /= np.linalg.norm(q, axis=1)[:, None]
    truth = eio.EurocTruth(np.array([10, 20]), np.array([[4.68, -1.78, 0.78], [1, 2, 3.0]]), q,
                           np.array([[-0.02, 0.03, 0.8], [0, 0, 0.0]]))
    eio.write_truth(tmp_path / "gt", truth)
    back = eio.read_truth_csv(tmp_path / "gt")
    for a, b in ((back.t_ns, truth.t_ns), (back.p_R_m, truth.p_R_m), (back.v_R_mps, truth.v_R_mps)):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_allclose(back.q_wxyz, q, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(eio.read_T_BS(tmp_path / "gt" / "sensor.yaml"), np.eye(4))


def test_missing_sensor_yaml_names_the_file(tmp_path: Path) -> None:
    with pytest.raises(DataFormatError, match=r"cam0/sensor\.yaml: no such sensor\.yaml"):
        eio.read_camera(tmp_path / "cam0" / "sensor.yaml")


@pytest.mark.parametrize(("line", "match"), [
    ("1403636579768555520,-0.1,0.14,0.02,8.0", r"data\.csv:4: expected 7 comma-separated"),
    ("1403636579768555520,-0.1,0.14,nan,8.0,-0.4,-2.4", r"data\.csv:4: non-finite value"),
    ("1403636579768555520,-0.1,0.14,x,8.0,-0.4,-2.4", r"data\.csv:4: not a number"),
    ("1403636579758555392,-0.1,0.14,0.02,8.0,-0.4,-2.4", r"data\.csv:4: timestamp .* does not"),
])
def test_malformed_csv_line_names_file_and_line(tmp_path: Path, line: str, match: str) -> None:
    path = _write(tmp_path / "imu0" / "data.csv", IMU_CSV.replace("\r\n\r\n", "\r\n") + line)
    with pytest.raises(DataFormatError, match=match):
        eio.read_imu_csv(path.parent)


@pytest.mark.parametrize(("change", "match"), [
    (("radial-tangential", "equidistant"), "distortion_model: 'equidistant' is not supported"),
    (("camera_model: pinhole", "camera_model: omni"), "only pinhole"),
    (("  rows: 4", "  rows: 3"), "T_BS: expected rows: 4, cols: 4"),
    (("intrinsics: [458.654,", "intrinsics: ["), r"intrinsics: expected 4 finite numbers"),
    (("1.76187114e-05]", "1.76187114e-05, 0.1]"), "distortion_coefficients: expected 4"),
    (("distortion_model: radial-tangential\n", ""), "distortion_model: missing"),
    (("  data: [0.0148655429818,", "  data: [2.0,"), "T_BS.data: not a rigid transform"),
])
def test_malformed_camera_yaml_is_a_clear_error(tmp_path: Path, change: tuple[str, str],
                                                match: str) -> None:
    assert change[0] in CAM0_YAML
    path = _write(tmp_path / "cam0" / "sensor.yaml", CAM0_YAML.replace(*change))
    with pytest.raises(DataFormatError, match=match) as err:
        eio.read_camera(path)
    assert str(path) in str(err.value)


def test_invalid_yaml_names_the_line_of_the_file(tmp_path: Path) -> None:
    path = _write(tmp_path / "sensor.yaml", CAM0_YAML.replace("rate_hz: 20", "rate_hz: [20"))
    with pytest.raises(DataFormatError, match=r"sensor\.yaml:\d+: not valid YAML"):
        eio.read_camera(path)


def test_image_list_errors_name_the_line(tmp_path: Path) -> None:
    cam = tmp_path / "cam0"
    _write(cam / "data" / "5.png", "x")
    _write(cam / "data.csv", "#timestamp [ns],filename\n5,5.png\n6,6.png\n")
    with pytest.raises(DataFormatError, match=r"data\.csv:3: image .*6\.png is not there"):
        eio.read_image_list(cam)
    _write(cam / "data.csv", "#timestamp [ns],filename\n5,5.png\n5\n")
    with pytest.raises(DataFormatError, match=r"data\.csv:3: expected 'timestamp \[ns\],"):
        eio.read_image_list(cam)
    with pytest.raises(DataFormatError, match=r"cam1/data\.csv: no such file"):
        eio.read_image_list(tmp_path / "cam1")


def test_truth_quaternion_must_be_unit(tmp_path: Path) -> None:
    truth = eio.EurocTruth(np.array([1]), np.zeros((1, 3)), np.array([[0.5, 0.0, 0.0, 0.0]]),
                           np.zeros((1, 3)))
    eio.write_truth(tmp_path / "gt", truth)
    with pytest.raises(DataFormatError, match=r"gt/data\.csv: record 0 .*quaternion norm 0\.5"):
        eio.read_truth_csv(tmp_path / "gt")
