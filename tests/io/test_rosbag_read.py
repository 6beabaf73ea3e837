"""ROS bag message readers: header stamps, NavSatFix covariance and status, speeds with and
without a header, images; a car log's sensor bag put on the IMU clock."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from odofuse.data.rosbag import load_rosbag
from odofuse.errors import DataFormatError
from odofuse.io import rosbag_read as rb
from odofuse.io.rosbag_write import _Msgs, write_sensor_bag


def _write(path: Path, ros1: bool, items: list[tuple[str, str, int, Any]]) -> Path:
    """A bag of ``(topic, type, record time ns, message)``."""
    if ros1:
        from rosbags.rosbag1 import Writer
        w = Writer(path)
    else:
        from rosbags.rosbag2 import Writer
        w = Writer(path, version=8)
    m = _Msgs(ros1)
    with w:
        conns: dict[str, Any] = {}
        for topic, typ, t, msg in items:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, typ, typestore=m.store)
            w.write(conns[topic], t, m.serialize(msg))
    return path


def _fix(m: _Msgs, t_ns: int, lat: float, status: int, cov: np.ndarray | None) -> Any:
    S = m.T["sensor_msgs/msg/NavSatStatus"]
    return m.T["sensor_msgs/msg/NavSatFix"](
        header=m.header(t_ns, "gps"), status=S(status=status, service=1), latitude=lat,
        longitude=8.0, altitude=100.0,
        position_covariance=np.zeros(9) if cov is None else cov.ravel(),
        position_covariance_type=0 if cov is None else 3)


@pytest.mark.parametrize("ros1", [True, False])
def test_header_stamps_covariance_and_no_fix(tmp_path: Path, ros1: bool) -> None:
    m = _Msgs(ros1)
    cov = np.array([[1.0, 0.1, 0.0], [0.1, 4.0, 0.0], [0.0, 0.0, 9.0]])
    base = 1_300_000_000_000_000_000
    items = []
    for k in range(5):  # recorded 50 ms after the stamp, out of stamp order
        t = base + (4 - k) * 100_000_000
        items.append(("/fix", "sensor_msgs/msg/NavSatFix", t + 50_000_000,
                      _fix(m, t, 49.0 + 1e-5 * (4 - k), -1 if k == 2 else 0, cov)))
    path = _write(tmp_path / ("a.bag" if ros1 else "a"), ros1, items)
    with rb.open_bag(path) as r:
        fx = rb.read_navsatfix(r, "/fix", path)
    assert fx.n_no_fix == 1
    assert list(fx.t_ns) == [base + k * 100_000_000 for k in (0, 1, 3, 4)]
    np.testing.assert_array_equal(fx.lla_deg_deg_m[:, 0], 49.0 + 1e-5 * np.array([0, 1, 3, 4]))
    np.testing.assert_array_equal(fx.cov_enu_m2, np.broadcast_to(cov, (4, 3, 3)))
    np.testing.assert_array_equal(fx.no_fix_t_ns, [base + 2 * 100_000_000])


def test_unknown_covariance_is_none_and_repeated_stamps_fail(tmp_path: Path) -> None:
    m = _Msgs(False)
    items = [("/fix", "sensor_msgs/msg/NavSatFix", 10, _fix(m, 5, 49.0, 0, None)),
             ("/fix", "sensor_msgs/msg/NavSatFix", 20, _fix(m, 5, 49.0, 0, None))]
    path = _write(tmp_path / "b", False, items)
    with rb.open_bag(path) as r, pytest.raises(DataFormatError,
                                                match="topic /fix: two messages share"):
        rb.read_navsatfix(r, "/fix", path)
    path = _write(tmp_path / "c", False, items[:1])
    with rb.open_bag(path) as r:
        assert rb.read_navsatfix(r, "/fix", path).cov_enu_m2 is None
        with pytest.raises(DataFormatError, match="topic /imu not in the bag; it has: /fix"):
            rb.read_imu(r, "/imu", path)


def test_imu_at_100_hz_is_put_on_the_gnss_clock(tmp_path: Path) -> None:
    """Without images the IMU is the frame clock; 10 Hz fixes land on their nearest
    IMU stamps."""
    m = _Msgs(False)
    items = []
    for k in range(100):
        t = 1_000_000_000 + k * 10_000_000
        imu = m.T["sensor_msgs/msg/Imu"](
            header=m.header(t, "imu"), orientation=m.quat(np.eye(3)),
            orientation_covariance=np.zeros(9), angular_velocity=m.vec([0, 0, 0.01 * k]),
            angular_velocity_covariance=np.zeros(9), linear_acceleration=m.vec([k, 0, 9.8]),
            linear_acceleration_covariance=np.zeros(9))
        items.append(("/imu", "sensor_msgs/msg/Imu", t, imu))
        if k % 10 == 0:
            items.append(("/fix", "sensor_msgs/msg/NavSatFix", t,
                          _fix(m, t + 1_000_000, 49.0 + 1e-6 * k, 0, None)))
    path = _write(tmp_path / "d", False, items)
    seq = load_rosbag(path, {"imu": "/imu", "gnss": "/fix"})
    assert len(seq) == 100 and seq.frames is None
    np.testing.assert_allclose(seq.imu.accel_mps2[:, 0], np.arange(100))
    np.testing.assert_allclose(seq.gps.t_s, np.arange(0, 100, 10) * 0.01, atol=1e-12)
    assert seq.ground_truth is None and seq.oxts is None


@pytest.mark.parametrize("ros1", [True, False])
def test_speed_at_header_stamps_or_record_times(tmp_path: Path, ros1: bool) -> None:
    """TwistStamped and TwistWithCovarianceStamped at their header stamps, std_msgs
    Float64 and Float32 (no header) at their record times."""
    m = _Msgs(ros1)
    T = m.T
    items = []
    for k in range(3):
        stamp, rec = 1_000_000_000 + k * 20_000_000, 1_005_000_000 + k * 20_000_000
        tw = T["geometry_msgs/msg/Twist"](linear=m.vec([2.0 + k, 0.5, 0]),
                                          angular=m.vec([0, 0, 0]))
        cov = T["geometry_msgs/msg/TwistWithCovariance"](twist=tw, covariance=np.zeros(36))
        items += [("/tw", "geometry_msgs/msg/TwistStamped", rec,
                   T["geometry_msgs/msg/TwistStamped"](header=m.header(stamp, "b"), twist=tw)),
                  ("/twc", "geometry_msgs/msg/TwistWithCovarianceStamped", rec,
                   T["geometry_msgs/msg/TwistWithCovarianceStamped"](
                       header=m.header(stamp, "b"), twist=cov)),
                  ("/f64", "std_msgs/msg/Float64", rec, T["std_msgs/msg/Float64"](data=2.0 + k)),
                  ("/f32", "std_msgs/msg/Float32", rec, T["std_msgs/msg/Float32"](data=2.0 + k)),
                  ("/str", "std_msgs/msg/String", rec, T["std_msgs/msg/String"](data="2"))]
    path = _write(tmp_path / ("s.bag" if ros1 else "s"), ros1, items)
    stamps = 1_000_000_000 + np.arange(3) * 20_000_000
    with rb.open_bag(path) as r:
        for topic, t_ns in (("/tw", stamps), ("/twc", stamps), ("/f64", stamps + 5_000_000),
                            ("/f32", stamps + 5_000_000)):
            t, v = rb.read_speed(r, topic, path)
            np.testing.assert_array_equal(t, t_ns)
            np.testing.assert_array_equal(v, [2.0, 3.0, 4.0])
        with pytest.raises(DataFormatError, match="topic /str is std_msgs/msg/String, "
                           "expected geometry_msgs/msg/TwistStamped or"):
            rb.read_speed(r, "/str", path)


def test_sensor_bag_on_a_jittery_imu_clock_keeps_every_fix(tmp_path: Path) -> None:
    """A 100 Hz IMU clock with +-1.5 ms jitter: every 10 Hz fix (stamped 3 ms after a
    nominal IMU time) and every 50 Hz Float64 speed finds its frame (half the median
    interval; half the smallest, 3.5 ms, loses 8 of the 40 fixes); the IMU states no
    orientation (REP-145)."""
    rng = np.random.default_rng(0)
    n, base = 400, 1_700_000_000_000_000_000
    t_imu = base + np.round((np.arange(n) * 0.01 + rng.uniform(-1.5e-3, 1.5e-3, n)) * 1e9)
    t_nom = base + np.arange(n) * 10_000_000
    lla = np.column_stack([49.0 + 1e-6 * np.arange(n), np.full(n, 8.4), np.full(n, 110.0)])
    topics = {"imu": "/imu/data", "gnss": "/gps/fix", "speed": "/vehicle/speed"}
    bag = write_sensor_bag(tmp_path / "car", topics, "mcap",
                           imu=(t_imu.astype(np.int64), np.tile([0.0, 0.0, 9.81], (n, 1)),
                                np.zeros((n, 3))),
                           gnss=(t_nom[::10] + 3_000_000, lla[::10]),
                           speed=(t_nom[::2] + 1_000_000, np.full(n // 2, 7.5)),
                           speed_type="std_msgs/msg/Float64")
    seq = load_rosbag(bag, topics)
    assert len(seq) == n and len(seq.gps) == n // 10 and len(seq.speed) == n // 2
    np.testing.assert_array_equal(seq.speed.speed_mps, 7.5)
    with rb.open_bag(bag) as r:
        _, _, msg = next(rb.messages(r, "/imu/data", ("sensor_msgs/msg/Imu",), bag))
    assert msg.orientation_covariance[0] == -1.0


def test_image_encodings_decode_to_gray(tmp_path: Path) -> None:
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 255, (6, 8, 3), dtype=np.uint8)
    m = _Msgs(False)
    gray = cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY)
    ok, png = cv2.imencode(".png", gray)
    assert ok
    img = m.T["sensor_msgs/msg/Image"]
    items = [
        ("/rgb", "sensor_msgs/msg/Image", 1, img(header=m.header(1, "c"), height=6, width=8,
                                                  encoding="rgb8", is_bigendian=0, step=24,
                                                  data=rgb.ravel())),
        ("/bgr", "sensor_msgs/msg/Image", 1, img(header=m.header(1, "c"), height=6, width=8,
                                                  encoding="bgr8", is_bigendian=0, step=24,
                                                  data=rgb[..., ::-1].copy().ravel())),
        ("/png", "sensor_msgs/msg/CompressedImage", 1, m.T["sensor_msgs/msg/CompressedImage"](
            header=m.header(1, "c"), format="png", data=png.ravel())),
        ("/y16", "sensor_msgs/msg/Image", 1, img(header=m.header(1, "c"), height=6, width=8,
                                                  encoding="mono16", is_bigendian=0, step=16,
                                                  data=np.zeros(96, np.uint8))),
    ]
    path = _write(tmp_path / "e", False, items)
    for topic in ("/rgb", "/bgr", "/png", "/y16"):
        with rb.open_bag(path) as r:
            t, rec, frame, size = rb.read_image_index(r, topic, path)
        key = Path(f"{path}/{topic.lstrip('/')}/{t[0]}")
        reader = rb.BagImageReader(path, {key: (topic, int(rec[0]))})
        if topic == "/y16":
            with pytest.raises(DataFormatError, match="encoding 'mono16' not supported"):
                reader(key)
            continue
        assert size == (8, 6) and frame == "c"
        np.testing.assert_array_equal(reader(key), gray)


def test_bag_paths(tmp_path: Path) -> None:
    with pytest.raises(DataFormatError, match="no such ROS bag"):
        rb.bag_files(tmp_path / "none.bag")
    with pytest.raises(DataFormatError, match="no metadata.yaml"):
        rb.bag_files(tmp_path)
    bad = tmp_path / "bad.bag"
    bad.write_bytes(b"#ROSBAG V2.0\ngarbage")
    with pytest.raises(DataFormatError, match="cannot open the ROS bag"), rb.open_bag(bad):
        pass


def test_skip_leaves_out_repeated_stamps_and_non_finite_samples(
        tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    """``on_bad_sample="skip"``: a repeated IMU stamp keeps its first message, a NaN
    sample and a repeated fix are left out, and each topic's count is in a warning;
    ``"error"`` stops at the first, naming the topic."""
    m = _Msgs(False)
    items = []
    for k in range(30):
        t = 1_000_000_000 + k * 10_000_000
        stamps = [t, t] if k == 7 else [t]  # a driver that publishes one sample twice
        for j, ts in enumerate(stamps):
            acc = [float("nan") if k == 12 else k + 100 * j, 0, 9.8]
            items.append(("/imu", "sensor_msgs/msg/Imu", t + j, m.T["sensor_msgs/msg/Imu"](
                header=m.header(ts, "imu"), orientation=m.quat(np.eye(3)),
                orientation_covariance=np.zeros(9), angular_velocity=m.vec([0, 0, 0]),
                angular_velocity_covariance=np.zeros(9), linear_acceleration=m.vec(acc),
                linear_acceleration_covariance=np.zeros(9))))
        if k % 10 == 0:
            for j in range(2 if k == 10 else 1):
                items.append(("/fix", "sensor_msgs/msg/NavSatFix", t + 2 + j,
                              _fix(m, t, 49.0 + 1e-6 * k, 0, None)))
    path = _write(tmp_path / "e", False, items)
    with pytest.raises(DataFormatError, match="topic /imu: two messages share"):
        load_rosbag(path, {"imu": "/imu", "gnss": "/fix"})
    with caplog.at_level("WARNING", logger="odofuse"):
        seq = load_rosbag(path, {"imu": "/imu", "gnss": "/fix"}, on_bad_sample="skip")
    assert len(seq) == 29  # the NaN sample is gone
    acc = seq.imu.accel_mps2[:, 0]
    assert np.all(np.isfinite(acc)) and 7.0 in acc and 107.0 not in acc
    assert len(seq.gps) == 3
    text = caplog.text
    assert "topic /imu: 1 messages with non-finite values skipped" in text
    assert "topic /imu: 1 messages with a repeated header stamp skipped" in text
    assert "topic /fix: 1 messages with a repeated header stamp skipped" in text
    with rb.open_bag(path) as r, pytest.raises(Exception, match="dataset.on_bad_sample"):
        rb.read_imu(r, "/imu", path, on_bad="drop")
