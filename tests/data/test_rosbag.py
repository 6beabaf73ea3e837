"""The ROS bag loader: bags written from a KITTI-layout drive read back as that drive."""

from __future__ import annotations

import dataclasses
import pickle
from pathlib import Path

import numpy as np
import pytest

from odofuse.data.loaders import load_kitti_raw
from odofuse.data.open import dataset_contents, open_dataset
from odofuse.data.rosbag import KITTI2BAG_TOPICS, load_rosbag
from odofuse.data.sequence import Sequence
from odofuse.errors import ConfigError, DataFormatError
from odofuse.io.kalibr import write_camchain
from odofuse.io.rosbag_write import write_kitti_raw_bag
from tests.data.conftest import TINY

STORAGES = ("rosbag1", "sqlite3", "mcap")


@pytest.fixture(scope="module")
def tiny_root(tiny_seq: Sequence) -> Path:
    return Path(tiny_seq.source)


@pytest.fixture(scope="module")
def bags(tiny_root: Path, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    out = tmp_path_factory.mktemp("bags")
    return {s: write_kitti_raw_bag(tiny_root, TINY.geo.date, TINY.geo.drive,
                                   out / ("tiny.bag" if s == "rosbag1" else f"tiny_{s}"), s)
            for s in STORAGES}


def _same(bag: Sequence, ref: Sequence, atol: float = 1e-12) -> None:
    np.testing.assert_array_equal(bag.t_s, ref.t_s)
    for a, b in ((bag.imu.accel_mps2, ref.imu.accel_mps2),
                 (bag.imu.gyro_radps, ref.imu.gyro_radps), (bag.imu.t_s, ref.imu.t_s),
                 (bag.gps.t_s, ref.gps.t_s), (bag.gps.lla_deg_deg_m, ref.gps.lla_deg_deg_m),
                 (bag.gps.p_enu_m, ref.gps.p_enu_m)):
        np.testing.assert_array_equal(a, b)
    assert bag.imu_rates == "interval_mean"  # each frame's rate: the mean since the last
    np.testing.assert_allclose(bag.ground_truth.T_world_body, ref.ground_truth.T_world_body,
                               rtol=0, atol=atol)
    assert (bag.ground_truth.world, bag.ground_truth.body) == \
        (ref.ground_truth.world, ref.ground_truth.body)
    np.testing.assert_allclose(bag.oxts.rpy_rad, ref.oxts.rpy_rad, rtol=0, atol=atol)
    np.testing.assert_array_equal(bag.oxts.filled_mask(), ref.oxts.filled_mask())
    assert bag.imu.records_per_sample == ref.imu.records_per_sample


@pytest.mark.parametrize("storage", STORAGES)
def test_bag_of_the_synthetic_drive_reads_back_as_the_drive(bags: dict[str, Path],
                                                            tiny_root: Path, storage: str) -> None:
    bag = load_rosbag(bags[storage], KITTI2BAG_TOPICS)
    ref = load_kitti_raw(tiny_root, TINY.geo.date, TINY.geo.drive)
    _same(bag, ref)
    assert bag.calib.image_size_px == ref.calib.image_size_px
    np.testing.assert_array_equal(bag.calib.K, ref.calib.K)
    assert bag.calib.baseline_m == ref.calib.baseline_m
    np.testing.assert_allclose(bag.calib.T_cam0_imu, ref.calib.T_cam0_imu, rtol=0, atol=1e-12)
    for i in (0, len(ref) - 1):
        np.testing.assert_array_equal(bag.frames.left(i), ref.frames.left(i))
        np.testing.assert_array_equal(bag.frames.right(i), ref.frames.right(i))
    assert bag.speed is not None and len(bag.speed) == len(ref)
    # the lazy image reader survives pickling (worker processes) and reopens the bag
    frames = pickle.loads(pickle.dumps(bag.frames))
    np.testing.assert_array_equal(frames.left(3), ref.frames.left(3))


def test_frame_selection_and_fingerprint(bags: dict[str, Path], tiny_root: Path) -> None:
    a = load_rosbag(bags["mcap"], KITTI2BAG_TOPICS, first=2, last=10, step=2)
    ref = load_kitti_raw(tiny_root, TINY.geo.date, TINY.geo.drive, 2, 10, 2)
    _same(a, ref)  # the IMU messages between the frames too (frame_records)
    assert a.imu.records_per_sample == 2
    again = load_rosbag(bags["mcap"], KITTI2BAG_TOPICS, first=2, last=10, step=2)
    assert a.fingerprint == again.fingerprint
    assert a.fingerprint != load_rosbag(bags["mcap"], KITTI2BAG_TOPICS).fingerprint
    other = load_rosbag(bags["sqlite3"], KITTI2BAG_TOPICS, None, 2, 10, 2)
    assert a.fingerprint != other.fingerprint


def test_imu_only_topics_give_an_oxts_style_sequence(bags: dict[str, Path],
                                                     tiny_root: Path) -> None:
    topics = {**KITTI2BAG_TOPICS, "left": None, "right": None}
    seq = load_rosbag(bags["rosbag1"], topics)
    assert seq.frames is None and seq.calib is None
    assert (seq.ground_truth.world, seq.ground_truth.body) == ("level", "imu")
    np.testing.assert_allclose(seq.ground_truth.p_world_m[0], 0.0, atol=1e-12)
    assert len(seq) == TINY.route.n_frames


def test_gnss_only_topics_give_the_fixes_as_the_clock_read_once(
        bags: dict[str, Path], monkeypatch: pytest.MonkeyPatch) -> None:
    """A bag with only NavSatFix (and a pose truth): one frame per fix, the fixes on it, and
    the GNSS topic is read once."""
    from odofuse.data.rosbag import loader

    calls: list[str] = []
    read = loader.rb.read_navsatfix

    def counted(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
        calls.append(args[1])
        return read(*args, **kwargs)

    monkeypatch.setattr(loader.rb, "read_navsatfix", counted)
    topics = {**KITTI2BAG_TOPICS, "left": None, "right": None, "imu": None}
    seq = load_rosbag(bags["mcap"], topics)
    assert calls == ["/kitti/oxts/gps/fix"]
    assert seq.imu is None and seq.frames is None
    assert len(seq) == len(seq.gps) == TINY.route.n_frames
    np.testing.assert_array_equal(seq.gps.t_s, seq.t_s)


def test_navsatfix_truth_is_positions_in_the_level_frame_of_the_fixes(
        bags: dict[str, Path]) -> None:
    """A NavSatFix truth (here the drive's own fixes) without images: positions in the
    fixes' level frame, about the same first fix, at the frame times; no attitude (identity
    rotations, ``truth_has_orientation`` False, no OxtsExtra). With a pose truth the flag
    is True."""
    topics = {**KITTI2BAG_TOPICS, "left": None, "right": None}
    seq = load_rosbag(bags["mcap"], {**topics, "truth": "/kitti/oxts/gps/fix"})
    assert seq.truth_has_orientation is False and seq.oxts is None
    gt = seq.ground_truth
    assert (gt.world, gt.body) == ("level", "imu")
    np.testing.assert_array_equal(gt.t_s, seq.t_s)
    np.testing.assert_allclose(gt.p_world_m, seq.gps.p_enu_m, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(gt.R_world_body, np.broadcast_to(np.eye(3), (len(gt), 3, 3)))
    first = load_rosbag(bags["mcap"], {**topics, "truth": "/kitti/oxts/gps/fix"}, first=4)
    # the level frame's origin is the first fix of the selection, for both
    np.testing.assert_allclose(first.ground_truth.p_world_m, first.gps.p_enu_m, atol=1e-9)
    assert load_rosbag(bags["mcap"], topics).truth_has_orientation is True


def test_open_dataset_and_contents_name_missing_topics(bags: dict[str, Path]) -> None:
    ds = {"name": "rosbag", "path": str(bags["sqlite3"]), "first": 0, "last": None,
          "step": 1, "topics": {**KITTI2BAG_TOPICS, "imu": "/imu/data"},
          "kalibr": {"camchain": None, "imu": None}}
    contents = dataset_contents(ds)
    assert contents.images and contents.ground_truth and not contents.imu_gps
    assert "dataset.topics.imu=/imu/data is not in the bag" in contents.missing["imu_gps"]
    assert "/kitti/oxts/gps/fix (sensor_msgs/msg/NavSatFix)" in contents.missing["imu_gps"]
    with pytest.raises(ConfigError, match="dataset.path: unset"):
        dataset_contents({**ds, "path": None})
    with pytest.raises(ConfigError, match="dataset.path: .* does not exist"):
        dataset_contents({**ds, "path": str(bags["sqlite3"]) + "_nope"})
    seq = open_dataset({**ds, "topics": KITTI2BAG_TOPICS}, Path("/nonexistent"))
    assert seq.name.startswith("rosbag/") and len(seq) == TINY.route.n_frames


def test_wrong_message_type_and_position_truth_with_images_are_errors(
        bags: dict[str, Path]) -> None:
    with pytest.raises(DataFormatError, match="topic /kitti/oxts/gps/fix is "
                       "sensor_msgs/msg/NavSatFix, expected sensor_msgs/msg/Imu"):
        load_rosbag(bags["rosbag1"], {**KITTI2BAG_TOPICS, "imu": "/kitti/oxts/gps/fix"})
    with pytest.raises(ConfigError, match="positions only.*camera truth needs the attitude"):
        load_rosbag(bags["rosbag1"], {**KITTI2BAG_TOPICS, "truth": "/kitti/oxts/gps/fix"})
    with pytest.raises(DataFormatError, match="not a ROS bag|no such ROS bag"):
        load_rosbag(bags["rosbag1"].with_suffix(".txt"), KITTI2BAG_TOPICS)


def test_kalibr_camchain_stands_in_for_camera_info(bags: dict[str, Path], tiny_root: Path,
                                                   tmp_path: Path) -> None:
    ref = load_kitti_raw(tiny_root, TINY.geo.date, TINY.geo.drive)
    chain = tmp_path / "camchain.yaml"
    write_camchain(chain, ref.calib)
    topics = {**KITTI2BAG_TOPICS, "left_info": None, "right_info": None}
    seq = load_rosbag(bags["mcap"], topics, {"camchain": str(chain)})
    np.testing.assert_allclose(seq.calib.K, ref.calib.K, rtol=0, atol=1e-12)
    assert seq.calib.baseline_m == pytest.approx(ref.calib.baseline_m, abs=1e-12)
    # /tf_static is in the bag, so its extrinsics are used
    np.testing.assert_allclose(seq.calib.T_cam0_imu, ref.calib.T_cam0_imu, rtol=0, atol=1e-12)
    with pytest.raises(Exception, match="no CameraInfo"):
        load_rosbag(bags["mcap"], topics)
    small = dataclasses.replace(ref.calib, image_size_px=(10, 10))
    write_camchain(chain, small)
    with pytest.raises(DataFormatError, match="camchain resolution"):
        load_rosbag(bags["mcap"], topics, {"camchain": str(chain)})


def test_kitti_0020_bag_reads_as_kitti_raw(kitti_root: Path, tmp_path: Path) -> None:
    """A ROS 1 bag of 2011_09_30_drive_0020 (OXTS only, 12 logger-filled records) loads
    as ``dataset=kitti_raw`` does: the same clock, IMU, fixes, truth and filled records."""
    raw = kitti_root / "raw"
    bag = write_kitti_raw_bag(raw, "2011_09_30", "0020", tmp_path / "d0020.bag", "rosbag1")
    seq = load_rosbag(bag, KITTI2BAG_TOPICS)
    ref = load_kitti_raw(raw, "2011_09_30", "0020")
    assert ref.oxts.filled_mask().sum() == 12
    # quaternions in the messages: the rotations agree to float64 rounding
    _same(seq, ref, atol=1e-12)


def test_kitti_0039_bag_loads_as_the_drive_folders(kitti_root: Path, tmp_path: Path) -> None:
    """A MCAP bag of 2011_09_26_drive_0039 (stereo, IMU, GPS) loads as ``kitti_raw`` does:
    ``T_cam0_imu``, which ``/tf_static`` carries as a quaternion, is a rotation in both (the
    reader projects KITTI's product of rounded matrices onto the nearest rotation), so the
    extrinsics and the camera truth through them agree to float rounding."""
    raw = kitti_root / "raw"
    bag = write_kitti_raw_bag(raw, "2011_09_26", "0039", tmp_path / "d0039", "mcap")
    seq = load_rosbag(bag, KITTI2BAG_TOPICS)
    ref = load_kitti_raw(raw, "2011_09_26", "0039")
    np.testing.assert_allclose(seq.calib.T_cam0_imu, ref.calib.T_cam0_imu, rtol=0, atol=1e-15)
    _same(seq, ref)
    np.testing.assert_array_equal(seq.calib.K, ref.calib.K)
    assert seq.calib.baseline_m == ref.calib.baseline_m
    for i in (0, 80, len(ref) - 1):
        np.testing.assert_array_equal(seq.frames.left(i), ref.frames.left(i))
        np.testing.assert_array_equal(seq.frames.right(i), ref.frames.right(i))


def test_unrectified_kalibr_pair_is_rectified_on_read(bags: dict[str, Path], tiny_root: Path,
                                                      tmp_path: Path) -> None:
    import yaml

    from odofuse.io.kalibr import read_camchain_pair
    from odofuse.vision.rectify import rectify_stereo

    ref = load_kitti_raw(tiny_root, TINY.geo.date, TINY.geo.drive)
    chain = tmp_path / "camchain.yaml"
    write_camchain(chain, ref.calib)
    doc = yaml.safe_load(chain.read_text())
    doc["cam0"]["distortion_coeffs"] = [-0.05, 0.01, 0.0, 0.0]
    chain.write_text(yaml.safe_dump(doc))
    topics = {**KITTI2BAG_TOPICS, "left_info": None, "right_info": None}
    seq = load_rosbag(bags["rosbag1"], topics, {"camchain": str(chain)})
    pair = read_camchain_pair(chain)
    rect = rectify_stereo(pair.K0, pair.D0, pair.K1, pair.D1, pair.size_px, pair.T_cam1_cam0,
                          ref.calib.T_cam0_imu)
    np.testing.assert_allclose(seq.calib.K, rect.calib.K)
    np.testing.assert_allclose(seq.calib.T_cam0_imu, rect.calib.T_cam0_imu, atol=1e-12)
    np.testing.assert_array_equal(seq.frames.left(2), rect.apply(0, ref.frames.left(2)))
    assert np.any(seq.frames.left(2) != ref.frames.left(2))  # the distortion was undone
    np.testing.assert_array_equal(seq.frames.right(2), rect.apply(1, ref.frames.right(2)))
