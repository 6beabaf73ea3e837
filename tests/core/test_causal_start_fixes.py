"""The fixes a causal track's initial state is made from (odofuse.core.imu
.causal_start_fixes, decision 0033): the first ``imu.align_window_s`` after the first fix
that shows a course."""

from __future__ import annotations

import numpy as np

from odofuse.core.geometry import rot_z, rpy_from_rot, wrap_angle
from odofuse.core.imu import (
    ImuParams,
    causal_start_fixes,
    gps_course_start_s,
    initial_fixes,
    run_dead_reckoning,
)
from odofuse.core.types import GpsFixes, ImuSamples

G = 9.81
YAW = 0.7


def _drive(rest_s: float, n: int = 200, accel_mps2: float = 1.0,
           seed: int = 0) -> tuple[ImuSamples, GpsFixes]:
    """A car standing ``rest_s`` s, then accelerating straight on at heading ``YAW``; its
    IMU nearly exact, its fixes with 1.5 m noise, both at 10 Hz."""
    t = np.arange(n) * 0.1
    moving = t >= rest_s
    s = np.where(moving, t - rest_s, 0.0)
    u = np.array([np.cos(YAW), np.sin(YAW), 0.0])
    R = rot_z(YAW)[0]
    f = np.tile(R.T @ [0.0, 0.0, G], (n, 1))
    f[moving] += R.T @ (accel_mps2 * u)
    rng = np.random.default_rng(seed)
    imu = ImuSamples(t, f + 1e-4 * rng.standard_normal((n, 3)),
                     1e-5 * rng.standard_normal((n, 3)))
    p = np.outer(0.5 * accel_mps2 * s**2, u) + 1.5 * rng.standard_normal((n, 3))
    return imu, GpsFixes(t, np.tile([49.0, 8.4, 100.0], (n, 1)), p)


def test_a_standing_car_takes_the_first_seconds() -> None:
    """No fix shows a course: the first ``imu.align_window_s`` of them, as IMU alone's."""
    imu, gps = _drive(rest_s=100.0)
    params = ImuParams()
    assert gps_course_start_s(gps, params) is None
    assert len(causal_start_fixes(imu, gps, params)) == \
        len(initial_fixes(imu, gps, params.align_window_s))


def test_a_drive_that_starts_at_rest_takes_the_seconds_after_its_first_course() -> None:
    """3 s at rest: the first 5 s of fixes hold 2 s of motion, in 4 of 5 noise draws too
    little for a course of 4 stds (heading 0, unknown); the 5 s after the first fix that
    shows a course give one in each, within 3 of its stated stds."""
    params = ImuParams()
    alone_courses = 0
    for seed in range(5):
        imu, gps = _drive(rest_s=3.0, seed=seed)
        alone = run_dead_reckoning(imu, params, gps=gps)
        assert alone.init.gps_used_s <= params.align_window_s + 1e-9
        alone_courses += "heading from GPS course" in alone.init.detail
        t_course = gps_course_start_s(gps, params)
        assert t_course is not None and 3.0 < t_course < 6.0
        fixes = causal_start_fixes(imu, gps, params)
        assert abs(fixes.t_s[-1] - (t_course + params.align_window_s)) < 0.1
        causal = run_dead_reckoning(imu, params, gps=gps, after_course=True)
        assert "heading from GPS course" in causal.init.detail
        assert causal.init.gps_used_s <= t_course + params.align_window_s + 1e-9
        yaw_err = wrap_angle(rpy_from_rot(causal.init.R_level_imu)[0, 2] - YAW)
        assert causal.init.yaw_sigma_rad is not None
        assert abs(yaw_err) < 3.0 * causal.init.yaw_sigma_rad
    assert alone_courses <= 1
