"""What the GPS track says of the motion at the start (odofuse.core.imu.gps_motion): the
course heading takes no fix whose fitted speed is within its noise."""

from __future__ import annotations

import numpy as np
import pytest

from odofuse.core.geometry import wrap_angle
from odofuse.core.imu import ImuParams, gps_heading
from odofuse.core.imu.gps_motion import COURSE_MIN_SPEED_SIGMAS
from odofuse.core.types import GpsFixes, ImuSamples

G = 9.81
LLA = np.array([49.0, 8.4, 100.0])


def _imu(t: np.ndarray) -> ImuSamples:
    return ImuSamples(t, np.tile([0.0, 0.0, G], (len(t), 1)), np.zeros((len(t), 3)))


def _courses_taken(n: int, draws: int, sigma_m: float = 1.5) -> int:
    """Of ``draws`` noise draws of a standing car's ``n`` fixes at 10 Hz, how many give a
    GPS course heading."""
    t = np.arange(n) * 0.1
    imu, R_rel = _imu(t), np.tile(np.eye(3), (n, 1, 1))
    taken = 0
    for seed in range(draws):
        p = np.random.default_rng(seed).standard_normal((n, 3)) * sigma_m
        _, sigma, _, _ = gps_heading(imu, GpsFixes(t, np.tile(LLA, (n, 1)), p), R_rel,
                                     ImuParams())
        taken += sigma is not None
    return taken


def test_a_standing_car_takes_no_gps_course() -> None:
    """A standing car's fixes are noise, and so is any course fitted to them. Of 400 draws,
    5 s of fixes give a course 7 times and 15 s twice (measured; decision 0033)."""
    assert COURSE_MIN_SPEED_SIGMAS == 4.0
    assert _courses_taken(50, 400) <= 9
    assert _courses_taken(150, 400) <= 3


@pytest.mark.parametrize("accel_mps2, t_start_s, measured", [(1.0, 1.0, 0.88), (0.5, 0.0, 0.90)])
def test_the_course_std_covers_its_error(accel_mps2, t_start_s, measured) -> None:
    """5 s of 1.5 m fixes of a car that starts moving early in them: over 200 draws the
    course heading's error over its stated std has an RMS near 1 (measured: ``measured``)."""
    n, yaw = 50, 0.7
    t = np.arange(n) * 0.1
    s = np.clip(t - t_start_s, 0.0, None)
    p_true = np.outer(0.5 * accel_mps2 * s**2, [np.cos(yaw), np.sin(yaw), 0.0])
    imu, R_rel = _imu(t), np.tile(np.eye(3), (n, 1, 1))
    z = []
    for seed in range(200):
        p = p_true + np.random.default_rng(seed).standard_normal((n, 3)) * 1.5
        yaw0, sigma, _, _ = gps_heading(imu, GpsFixes(t, np.tile(LLA, (n, 1)), p), R_rel,
                                        ImuParams())
        assert sigma is not None
        z.append(float(wrap_angle(yaw0 - yaw)) / sigma)
    rms = float(np.sqrt(np.mean(np.square(z))))
    assert measured / 1.25 < rms < measured * 1.25
