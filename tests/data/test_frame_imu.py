"""Each selected frame's IMU sample from the records between the frames
(odofuse.data.loaders.frame_imu; the readers' use of it: tests/data/test_loaders.py)."""

from __future__ import annotations

import numpy as np

from odofuse.data.loaders.frame_imu import centred_means, frame_records, interval_means


def test_interval_means_average_the_samples_since_the_previous_selected_one() -> None:
    rng = np.random.default_rng(7)
    x = rng.normal(size=(10, 3))
    np.testing.assert_array_equal(interval_means(x, np.arange(10)), x)  # step 1: as read
    out = interval_means(x, np.array([1, 4, 6, 9]))
    np.testing.assert_array_equal(out[0], x[1])  # the first frame has no interval
    np.testing.assert_allclose(out[1:], [x[2:5].mean(0), x[5:7].mean(0), x[7:10].mean(0)])
    real = np.ones(10, bool)
    real[[3, 5, 6]] = False  # filled in by the logger: not in any mean
    out = interval_means(x, np.array([1, 4, 6, 9]), real)
    np.testing.assert_allclose(out[1], x[[2, 4]].mean(0))
    np.testing.assert_array_equal(out[2], x[6])  # no real sample in 5..6: the frame's own


def test_centred_means_average_the_samples_around_each_selected_one() -> None:
    rng = np.random.default_rng(8)
    x = rng.normal(size=(12, 2))
    np.testing.assert_array_equal(centred_means(x, np.arange(12)), x)  # step 1: as read
    out = centred_means(x, np.array([0, 2, 4, 7, 11]))
    np.testing.assert_array_equal(out[[0, 4]], x[[0, 11]])  # the ends keep their own
    np.testing.assert_allclose(out[1], 0.25 * x[1] + 0.5 * x[2] + 0.25 * x[3])
    np.testing.assert_allclose(out[2], 0.25 * x[3] + 0.5 * x[4] + 0.25 * x[5])  # h = 1
    np.testing.assert_allclose(out[3], x[6:9].mean(0))  # h = 1.5: records 6-8 whole
    # a linear signal (a constant jerk-free acceleration ramp) keeps its value at the frame
    ramp = np.arange(12.0)[:, None]
    np.testing.assert_allclose(centred_means(ramp, np.array([0, 3, 6, 9, 11]))[:, 0],
                               [0, 3, 6, 9, 11])
    real = np.ones(12, bool)
    real[[1, 2, 3]] = False
    np.testing.assert_array_equal(centred_means(x, np.array([0, 2, 4]), real)[1], x[2])


def test_frame_records_average_the_rates_and_accelerations_of_real_records_only() -> None:
    rec = np.zeros((10, 30))
    rec[:, 11:14] = np.arange(10.0)[:, None]  # ax..az
    rec[:, 17:20] = 10.0 * np.arange(10.0)[:, None]  # wx..wz
    rec[:, 0] = np.arange(10.0)  # lat: the frame's own
    rec[4, 27:30] = -1  # filled in by the logger
    out = frame_records(rec, np.array([0, 3, 6, 9]))
    np.testing.assert_array_equal(out[:, 0], [0, 3, 6, 9])
    np.testing.assert_allclose(out[:, 17], [0.0, 20.0, 55.0, 80.0])  # (5+6)/2 without 4
    np.testing.assert_allclose(out[:, 11], [0.0, 2.5, 6.0, 9.0])  # 2, 3 (not 4) around 3
    np.testing.assert_array_equal(frame_records(rec, np.arange(10)), rec)
