"""The EuRoC loader: the tiny synthetic drive written as an ASL folder reads back as the
drive; a 200 Hz IMU, a late truth, a distorted pair and EuRoC's own calibration."""

from __future__ import annotations

import pickle
import shutil
from pathlib import Path

import numpy as np
import pytest

from odofuse.core.geometry import inv_T
from odofuse.data.euroc import IMU_FROM_SENSOR, load_euroc
from odofuse.data.euroc_write import write_euroc
from odofuse.data.open import dataset_contents, open_dataset
from odofuse.data.sequence import Sequence
from odofuse.errors import ConfigError, DataFormatError
from odofuse.io import euroc as eio
from tests.io.test_euroc import CAM0_YAML

# MH_01_easy/mav0/cam1/sensor.yaml's calibration (cam0's is CAM0_YAML)
CAM1 = {"T_BS": [0.0125552670891, -0.999755099723, 0.0182237714554, -0.0198435579556,
                 0.999598781151, 0.0130119051815, 0.0251588363115, 0.0453689425024,
                 -0.0253898008918, 0.0179005838253, 0.999517347078, 0.00786212447038,
                 0.0, 0.0, 0.0, 1.0],
        "intrinsics": [457.587, 456.134, 379.999, 255.238],
        "distortion": [-0.28368365, 0.07451284, -0.00010473, -3.55590700e-05]}


@pytest.fixture(scope="module")
def asl(tiny_seq: Sequence, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_euroc(tiny_seq, tmp_path_factory.mktemp("euroc") / "tiny")


def _ds(path: Path, **kw: object) -> dict:
    return {"name": "euroc", "path": str(path), "first": 0, "last": None, "step": 1, **kw}


def test_asl_folder_of_the_drive_reads_back_as_the_drive(asl: Path, tiny_seq: Sequence) -> None:
    seq = load_euroc(asl.parent)
    ref = tiny_seq
    assert seq.name == "euroc/tiny" and seq.platform == "mav" and len(seq) == len(ref)
    np.testing.assert_allclose(seq.t_s, ref.t_s, rtol=0, atol=1e-9)
    np.testing.assert_allclose(seq.imu.accel_mps2, ref.imu.accel_mps2, rtol=0, atol=1e-12)
    np.testing.assert_allclose(seq.imu.gyro_radps, ref.imu.gyro_radps, rtol=0, atol=1e-12)
    # window means centred on each frame: the rate there, as the drive's own records
    assert seq.imu_rates == ref.imu_rates == "instantaneous"
    np.testing.assert_allclose(seq.ground_truth.T_world_body, ref.ground_truth.T_world_body,
                               rtol=0, atol=1e-9)
    assert (seq.ground_truth.world, seq.ground_truth.body) == ("cam0_first", "cam0")
    # no distortion, equal intrinsics, cam1 along x: the pair is used as it is
    np.testing.assert_array_equal(seq.calib.K, ref.calib.K)
    assert seq.calib.baseline_m == pytest.approx(ref.calib.baseline_m, abs=1e-12)
    assert seq.calib.image_size_px == ref.calib.image_size_px
    np.testing.assert_allclose(seq.calib.T_cam0_imu, ref.calib.T_cam0_imu, rtol=0, atol=1e-12)
    for i in (0, len(ref) - 1):
        np.testing.assert_array_equal(seq.frames.left(i), ref.frames.left(i))
        np.testing.assert_array_equal(seq.frames.right(i), ref.frames.right(i))
    # the truth in the gravity-aligned frame, and the attitude and velocity the IMU starts from
    np.testing.assert_allclose(seq.oxts.rpy_rad, ref.oxts.rpy_rad, rtol=0, atol=1e-9)
    np.testing.assert_allclose(seq.oxts.v_enu_mps, ref.oxts.v_enu_mps, rtol=0, atol=1e-12)
    lvl = seq.truth_level
    assert (lvl.world, lvl.body) == ("level", "imu")
    np.testing.assert_array_equal(lvl.p_world_m[0], np.zeros(3))
    assert seq.gps is None and seq.speed is None
    assert seq.t0_unix_s == pytest.approx(1403636579.7635555)


def test_imu_file_holds_the_vi_sensor_axes(asl: Path, tiny_seq: Sequence) -> None:
    """At rest imu0's x axis (the VI-Sensor's up) carries gravity; the reader turns the
    samples back into odofuse's axes (x forward, y left, z up)."""
    _, _, accel = eio.read_imu_csv(asl / "imu0")
    assert accel[0, 0] == pytest.approx(9.81, abs=0.1) and abs(accel[0, 2]) < 0.1
    np.testing.assert_allclose(accel, tiny_seq.imu.accel_mps2 @ IMU_FROM_SENSOR, atol=1e-12)


def test_200hz_imu_is_averaged_onto_the_frame_clock(tiny_seq: Sequence, tmp_path: Path) -> None:
    """Ten samples a frame interval, linear between the drive's samples x: a frame's sample is
    the mean of the eleven within half an interval, x_k + 1.5/11 (x_k+1 - 2 x_k + x_k-1);
    the first frame's window is one-sided (offsets 0..0.5: the value a quarter in)."""
    root = write_euroc(tiny_seq, tmp_path / "hz", imu_per_frame=10)
    t_ns, _, _ = eio.read_imu_csv(root / "imu0")
    assert len(t_ns) == 10 * (len(tiny_seq) - 1) + 1
    seq = load_euroc(root)
    a, ref = seq.imu.accel_mps2, tiny_seq.imu.accel_mps2
    mean = ref[1:-1] + 1.5 / 11 * (ref[2:] - 2 * ref[1:-1] + ref[:-2])
    np.testing.assert_allclose(a[1:-1], mean, rtol=0, atol=1e-9)
    np.testing.assert_allclose(a[0], 0.75 * ref[0] + 0.25 * ref[1], rtol=0, atol=1e-9)
    assert np.abs(a[0] - ref[0]).max() > 1e-6  # the ends are not the picked sample


def test_truth_starting_after_the_cameras_leaves_the_early_frames_out(
        asl: Path, tiny_seq: Sequence, tmp_path: Path) -> None:
    root = tmp_path / "late" / "mav0"
    shutil.copytree(asl, root)
    csv = root / "state_groundtruth_estimate0" / "data.csv"
    lines = csv.read_text().splitlines()
    csv.write_text("\n".join([lines[0], *lines[4:]]) + "\n")  # the truth starts at frame 3
    seq = load_euroc(root)
    assert len(seq) == len(tiny_seq) - 3 and "3 cam0 frames before" in seq.source
    np.testing.assert_allclose(seq.t_s, tiny_seq.t_s[3:] - tiny_seq.t_s[3], atol=1e-9)
    T = tiny_seq.ground_truth.T_world_body[3:]
    np.testing.assert_allclose(seq.ground_truth.T_world_body, inv_T(T[0]) @ T, atol=1e-9)
    np.testing.assert_array_equal(seq.frames.left(0), tiny_seq.frames.left(3))


def test_distorted_pair_is_rectified_on_read(tiny_seq: Sequence, tmp_path: Path) -> None:
    from odofuse.vision.rectify import rectify_stereo

    D0, D1 = np.array([-0.05, 0.01, 0.0, 0.0]), np.array([-0.04, 0.01, 0.001, 0.0])
    root = write_euroc(tiny_seq, tmp_path / "dist", distortion=(D0, D1))
    seq = load_euroc(root)
    ref = tiny_seq.calib
    T10 = np.eye(4)
    T10[0, 3] = -ref.baseline_m
    rect = rectify_stereo(ref.K, D0, ref.K, D1, ref.image_size_px, T10, ref.T_cam0_imu)
    np.testing.assert_allclose(seq.calib.K, rect.calib.K, atol=1e-9)
    np.testing.assert_allclose(seq.calib.T_cam0_imu, rect.calib.T_cam0_imu, atol=1e-9)
    assert seq.calib.baseline_m == pytest.approx(rect.calib.baseline_m, abs=1e-9)
    left = seq.frames.left(2)
    np.testing.assert_array_equal(left, rect.apply(0, tiny_seq.frames.left(2)))
    np.testing.assert_array_equal(seq.frames.right(2), rect.apply(1, tiny_seq.frames.right(2)))
    assert np.any(left != tiny_seq.frames.left(2))  # the distortion was undone
    frames = pickle.loads(pickle.dumps(seq.frames))  # worker processes get the remap tables
    np.testing.assert_array_equal(frames.left(2), left)


def test_euroc_calibration_rectifies_to_its_baseline(tmp_path: Path) -> None:
    """MH_01_easy's calibration: the rectified baseline is the 11.0 cm of the VI-Sensor, the
    IMU's axes in the rectified cam0 are within 2 deg of x forward / z up, and a sample at
    rest (gravity on the VI-Sensor's x) reads as up."""
    from odofuse.vision.image_io import write_gray_png

    root = tmp_path / "MH_01_easy" / "mav0"
    img = np.random.default_rng(0).integers(0, 255, (480, 752), dtype=np.uint8)
    cam0 = root / "cam0"
    (cam0 / "data").mkdir(parents=True)
    (cam0 / "sensor.yaml").write_text(CAM0_YAML)
    for t in (1, 50000001):
        write_gray_png(cam0 / "data" / f"{t}.png", img)
    (cam0 / "data.csv").write_text("#timestamp [ns],filename\n1,1.png\n50000001,50000001.png\n")
    i = CAM1["intrinsics"]
    K1 = np.array([[i[0], 0.0, i[2]], [0.0, i[1], i[3]], [0.0, 0.0, 1.0]])
    eio.write_camera(root / "cam1", eio.EurocCamera(
        K1, np.array(CAM1["distortion"]), (752, 480), np.array(CAM1["T_BS"]).reshape(4, 4),
        20.0), [1, 50000001], [cam0 / "data" / "1.png"] * 2)
    eio.write_imu(root / "imu0", np.eye(4), 200.0, np.array([1, 50000001]),
                  np.zeros((2, 3)), np.tile([9.81, 0.0, 0.0], (2, 1)))
    seq = load_euroc(root.parent)
    assert seq.calib.baseline_m == pytest.approx(0.1101, abs=0.0005)
    R = seq.calib.T_cam0_imu[:3, :3]  # imu x (forward) is cam z, imu z (up) is cam -y
    R_ideal = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
    angle = np.degrees(np.arccos(np.clip((np.trace(R_ideal.T @ R) - 1) / 2, -1, 1)))
    assert angle < 2.0
    np.testing.assert_allclose(seq.imu.accel_mps2[0], [0.0, 0.0, 9.81], atol=1e-12)
    assert seq.ground_truth is None and seq.truth_level is None
    assert seq.frames.left(0).shape == (480, 752)


def test_selection_fingerprint_and_dispatch(asl: Path, tiny_seq: Sequence) -> None:
    a = open_dataset(_ds(asl, first=2, last=10, step=2), Path("unused"))
    np.testing.assert_allclose(a.t_s, tiny_seq.t_s[2:11:2] - tiny_seq.t_s[2], atol=1e-9)
    np.testing.assert_array_equal(a.frames.left(1), tiny_seq.frames.left(4))
    assert a.fingerprint == load_euroc(asl, 2, 10, 2).fingerprint
    assert a.fingerprint != load_euroc(asl).fingerprint
    c = dataset_contents(_ds(asl))
    assert (c.images, c.imu, c.imu_gps, c.ground_truth, c.speed) == (True, True, False, True,
                                                                      False)
    assert "EuRoC records no GPS" in c.missing["imu_gps"]


def test_path_errors(asl: Path, tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="dataset.path: unset; dataset=euroc"):
        dataset_contents({**_ds(asl), "path": None})
    with pytest.raises(ConfigError, match=r"dataset.path: .*nowhere is not a folder"):
        dataset_contents(_ds(tmp_path / "nowhere"))
    (tmp_path / "empty").mkdir()
    with pytest.raises(ConfigError, match=r"no EuRoC ASL folder at .*empty \(looked for"):
        open_dataset(_ds(tmp_path / "empty"), Path("unused"))
    root = tmp_path / "nocal" / "mav0"
    shutil.copytree(asl, root)
    (root / "cam1" / "sensor.yaml").unlink()
    with pytest.raises(DataFormatError, match=r"cam1/sensor\.yaml: no such sensor\.yaml"):
        open_dataset(_ds(root.parent), Path("unused"))
