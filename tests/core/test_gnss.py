"""GPS sensor model: thesis Tables 2-3, the ENU -> local rotation, noise, course over ground."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

from odofuse.core.geometry import rpy_from_rot, wrap_angle
from odofuse.core.gnss import (
    ACCURACY_UNITS,
    CONVERSION,
    SERVICE_ACCURACY_M,
    GpsParams,
    convert_accuracy,
    course_over_ground,
    enu_to_local,
    gps_errors,
    gps_trajectory,
    local_to_enu,
    outage_mask,
    recorded_gps,
    resolve_simulate,
    sigma_per_axis_m,
    simulate_gps,
    slope_noise_gain,
)
from odofuse.core.types import GpsFixes
from odofuse.errors import ConfigError

# KITTI 2011_09_26 latitude/longitude, for synthetic fixes.
_LLA0 = np.array([49.0, 8.45, 120.0])


def _fixes(p_enu_m: np.ndarray, dt_s: float = 0.1) -> GpsFixes:
    n = len(p_enu_m)
    return GpsFixes(np.arange(n) * dt_s, np.tile(_LLA0, (n, 1)), p_enu_m)


# --- Tables 2 and 3 -------------------------------------------------------------------------


def test_table2_values() -> None:
    assert dict(SERVICE_ACCURACY_M) == {"SPS": 1.5, "SBAS": 0.6, "DGPS": 0.4, "PPP": 0.1,
                                        "RTK": 0.01}


def test_table3_thesis_examples() -> None:
    assert convert_accuracy(1.5, "CEP", "RMS") == pytest.approx(1.27, abs=0.005)
    assert convert_accuracy(1.0, "R95", "RMS") == pytest.approx(0.409)
    assert convert_accuracy(2.0, "RMS", "2DRMS") == pytest.approx(5.66)
    assert CONVERSION["R99.7"]["2DRMS"] == 0.830


@pytest.mark.parametrize("a", ACCURACY_UNITS)
@pytest.mark.parametrize("b", ACCURACY_UNITS)
def test_table3_there_and_back_is_identity_within_rounding(a: str, b: str) -> None:
    assert convert_accuracy(convert_accuracy(1.0, a, b), b, a) == pytest.approx(1.0, abs=5e-3)
    # going through RMS agrees with the direct entry (the table is one scale per measure)
    via_rms = convert_accuracy(convert_accuracy(1.0, a, "RMS"), "RMS", b)
    assert via_rms == pytest.approx(convert_accuracy(1.0, a, b), rel=5e-3)


def test_table3_rms_row_matches_circular_normal_theory() -> None:
    """RMS = per-axis sigma: CEP, R95, R99.7 are quantiles of a 2-D circular normal."""
    expected = {
        "CEP": np.sqrt(chi2.ppf(0.5, 2)),
        "DRMS": np.sqrt(2.0),
        "R95": np.sqrt(chi2.ppf(0.95, 2)),
        "2DRMS": 2.0 * np.sqrt(2.0),
        "R99.7": np.sqrt(chi2.ppf(0.997, 2)),
    }
    for unit, factor in expected.items():
        assert CONVERSION["RMS"][unit] == pytest.approx(factor, abs=0.01)


def test_units_are_case_insensitive() -> None:
    assert convert_accuracy(1.0, "r95", "rms") == convert_accuracy(1.0, "R95", "RMS")


def test_unknown_unit_names_the_key_and_the_allowed_values() -> None:
    with pytest.raises(ConfigError, match=r"gps\.accuracy_unit.*'CEP50'.*RMS, CEP, DRMS"):
        convert_accuracy(1.0, "CEP50", "RMS")
    with pytest.raises(ConfigError, match=r"gps\.accuracy_unit"):
        sigma_per_axis_m("SPS", "sigma")


def test_unknown_service_names_the_key_and_the_allowed_values() -> None:
    with pytest.raises(ConfigError, match=r"gps\.service.*'GLONASS'.*SPS, SBAS, DGPS, PPP, RTK"):
        sigma_per_axis_m("GLONASS", "RMS")
    with pytest.raises(ConfigError, match=r"gps\.service"):
        GpsParams(service="L5")


def test_sigma_per_axis() -> None:
    assert sigma_per_axis_m("SPS", "RMS") == 1.5
    assert sigma_per_axis_m("sps", "CEP") == pytest.approx(1.5 * 0.849)
    assert sigma_per_axis_m("RTK", "R95") == pytest.approx(0.01 * 0.409)
    assert sigma_per_axis_m("SPS", "CEP", sigma_m=0.3) == 0.3
    with pytest.raises(ConfigError, match=r"gps\.sigma_m"):
        sigma_per_axis_m("SPS", "RMS", sigma_m=-1.0)


# --- ENU -> local ---------------------------------------------------------------------------


def test_enu_to_local_is_the_thesis_formula() -> None:
    theta = 0.3
    e, n, u = 3.0, -2.0, 1.5
    L, M, U = enu_to_local(np.array([e, n, u]), theta)
    assert L == pytest.approx(e * np.cos(theta) - n * np.sin(theta))
    assert M == pytest.approx(e * np.sin(theta) + n * np.cos(theta))
    assert U == u


def test_enu_local_round_trip_and_norm() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        p = rng.normal(scale=100.0, size=(50, 3))
        theta = rng.uniform(-np.pi, np.pi)
        q = enu_to_local(p, theta)
        np.testing.assert_allclose(np.linalg.norm(q, axis=1), np.linalg.norm(p, axis=1))
        np.testing.assert_allclose(local_to_enu(q, theta), p, atol=1e-9)


# --- parameters, simulation -----------------------------------------------------------------


def test_gps_params_validate() -> None:
    p = GpsParams()
    assert (p.service, p.accuracy_unit, p.sigma_m) == ("SPS", "RMS", None)
    np.testing.assert_allclose(p.sigma_enu_m, [1.5, 1.5, 2.25])
    with pytest.raises(ConfigError, match=r"gps\.outages_s"):
        GpsParams(outages_s=((5.0, 2.0),))
    with pytest.raises(ConfigError, match=r"gps\.vertical_factor"):
        GpsParams(vertical_factor=-1.0)


def test_simulate_gps_noise_statistics_and_seed() -> None:
    truth = _fixes(np.zeros((20000, 3)))
    params = GpsParams(service="DGPS", accuracy_unit="CEP")
    a = simulate_gps(truth, params, np.random.default_rng(7))
    b = simulate_gps(truth, params, np.random.default_rng(7))
    c = simulate_gps(truth, params, np.random.default_rng(8))
    np.testing.assert_array_equal(a.p_enu_m, b.p_enu_m)
    assert not np.allclose(a.p_enu_m, c.p_enu_m)
    sigma = 0.4 * 0.849
    std = a.p_enu_m.std(axis=0)
    np.testing.assert_allclose(std, [sigma, sigma, 1.5 * sigma], rtol=0.03)
    np.testing.assert_allclose(a.p_enu_m.mean(axis=0), 0.0, atol=0.02)
    # noise is white: no correlation between consecutive fixes
    e = a.p_enu_m[:, 0]
    assert abs(np.corrcoef(e[:-1], e[1:])[0, 1]) < 0.03


def test_white_model_is_the_thesis_draw_and_multipath_leaves_it_alone() -> None:
    t = np.arange(500) * 0.1
    params = GpsParams(sigma_m=1.5)
    expected = np.random.default_rng(3).standard_normal((500, 3)) * params.sigma_enu_m
    np.testing.assert_array_equal(gps_errors(t, params, np.random.default_rng(3)), expected)
    jumpy = GpsParams(sigma_m=1.5, multipath_rate_hz=0.05, multipath_m=4.0,
                      multipath_duration_s=3.0)
    mp = gps_errors(t, jumpy, np.random.default_rng(3)) - expected
    assert np.any(mp != 0)
    np.testing.assert_array_equal(mp[:, 2], 0.0)  # horizontal offsets
    on = np.hypot(mp[:, 0], mp[:, 1]) > 0
    assert 0 < on.mean() < 0.6


def test_multipath_jumps_have_the_configured_rate_size_and_duration() -> None:
    t = np.arange(200000) * 0.1  # 20000 s
    params = GpsParams(sigma_m=0.0, multipath_rate_hz=0.01, multipath_m=5.0,
                       multipath_duration_s=4.0)
    mp = gps_errors(t, params, np.random.default_rng(4))
    r = np.hypot(mp[:, 0], mp[:, 1])
    on = r > 0
    starts = np.flatnonzero(on[1:] & ~on[:-1])
    # about rate x span episodes (fewer where two overlap), each held for the duration
    assert 0.85 * 200 < len(starts) <= 1.1 * 200
    assert on.mean() == pytest.approx(0.01 * 4.0, rel=0.2)
    # sizes U(0.5, 1.5) x 5 m (a few overlapping jumps add up to other sizes)
    assert np.median(r[on]) == pytest.approx(5.0, rel=0.1)
    assert np.mean((r[on] >= 2.5 - 1e-9) & (r[on] <= 7.5 + 1e-9)) > 0.9


def test_gauss_markov_gps_errors_are_correlated_over_tau() -> None:
    """Std = the service sigma per axis; autocorrelation at lag L ~ exp(-L dt / tau) (the
    averaging of 300 fixes no longer divides the error by sqrt(300))."""
    dt, tau = 0.1, 10.0
    t = np.arange(100000) * dt  # 10000 s = 1000 tau
    params = GpsParams(sigma_m=1.5, error_model="gauss_markov", correlation_time_s=tau)
    e = gps_errors(t, params, np.random.default_rng(5))
    np.testing.assert_allclose(e.std(axis=0), params.sigma_enu_m, rtol=0.08)
    x = (e - e.mean(axis=0)) / e.std(axis=0)
    for lag_s in (1.0, 5.0, 10.0, 20.0):
        lag = int(round(lag_s / dt))
        rho = np.mean(x[:-lag] * x[lag:])  # the three axes together
        assert rho == pytest.approx(np.exp(-lag_s / tau), abs=0.06), lag_s
    # a 30 s mean is barely better than one fix (white: 1.5 / sqrt(300) = 0.09 m)
    means = e[:99900, 0].reshape(-1, 300).mean(axis=1)
    assert means.std() > 0.5


@pytest.mark.parametrize(("kwargs", "key"), [
    ({"error_model": "pink"}, "gps.error_model"),
    ({"correlation_time_s": 0.0}, "gps.correlation_time_s"),
    ({"multipath_rate_hz": -1.0}, "gps.multipath_rate_hz"),
    ({"multipath_m": float("nan")}, "gps.multipath_m"),
    ({"multipath_duration_s": 0.0}, "gps.multipath_duration_s"),
])
def test_gps_error_model_settings_are_validated(kwargs: dict, key: str) -> None:
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        GpsParams(**kwargs)


def test_simulate_gps_moves_lla_with_enu() -> None:
    geodesy = pytest.importorskip("odofuse.core.geodesy")
    truth = _fixes(np.zeros((200, 3)))
    noisy = simulate_gps(truth, GpsParams(sigma_m=5.0), np.random.default_rng(1))
    back = geodesy.lla_to_enu(noisy.lla_deg_deg_m, _LLA0)
    np.testing.assert_allclose(back, noisy.p_enu_m, atol=1e-3)


def test_outages_remove_fixes_without_changing_the_others() -> None:
    truth = _fixes(np.zeros((100, 3)))
    full = simulate_gps(truth, GpsParams(), np.random.default_rng(0))
    cut = simulate_gps(truth, GpsParams(outages_s=((2.0, 3.0), (8.0, 100.0))),
                       np.random.default_rng(0))
    keep = ~outage_mask(truth.t_s, ((2.0, 3.0), (8.0, 100.0)))
    assert len(cut) == keep.sum() == 100 - 10 - 20
    assert not np.any((cut.t_s >= 2.0 - 1e-9) & (cut.t_s < 3.0 - 1e-9))
    np.testing.assert_array_equal(cut.p_enu_m, full.p_enu_m[keep])


# --- course over ground, GPS-alone track -----------------------------------------------------


def _circle(n: int = 400, radius_m: float = 50.0, speed_mps: float = 10.0):
    t = np.arange(n) * 0.1
    ang = speed_mps / radius_m * t
    p = np.stack([radius_m * np.sin(ang), radius_m * (1 - np.cos(ang)), np.zeros(n)], axis=1)
    return t, p, ang  # heading = ang (starts east, turns left)


def test_course_over_ground_on_a_circle() -> None:
    t, p, heading = _circle()
    yaw, v = course_over_ground(t, p, window_s=2.0, min_speed_mps=2.0)
    inner = slice(20, -20)  # full windows
    assert np.abs(wrap_angle(yaw[inner] - heading[inner])).max() < 1e-9
    # the LS slope over a symmetric window on a circle is slightly below the speed
    np.testing.assert_allclose(np.hypot(v[inner, 0], v[inner, 1]), 10.0, rtol=0.01)


def test_slope_noise_gain_is_the_velocity_fits_std() -> None:
    """Over 2000 draws of unit white noise on 5 s of fixes at 10 Hz, the std of the fitted
    velocity at each fix is ``slope_noise_gain`` (to 5 %): the windows cut short at either
    end have the larger gain (0.36 against 0.13 1/s in the middle for a 4 s window)."""
    t = np.arange(50) * 0.1
    gain = slope_noise_gain(t, 2.0)
    rng = np.random.default_rng(0)
    v = np.array([course_over_ground(t, rng.standard_normal((50, 3)), 4.0, 0.0)[1][:, 0]
                  for _ in range(2000)])
    np.testing.assert_allclose(v.std(axis=0) / gain, 1.0, atol=0.05)
    assert gain[0] > 2.5 * gain[25]
    assert np.isinf(slope_noise_gain(np.array([0.0, 5.0]), 1.0)).all()


def test_course_is_held_while_slow() -> None:
    t = np.arange(100) * 0.1
    p = np.zeros((100, 3))
    p[:50, 1] = 10.0 * t[:50]  # north at 10 m/s, then stopped
    p[50:, 1] = p[49, 1]
    yaw, _ = course_over_ground(t, p, window_s=1.0, min_speed_mps=2.0)
    np.testing.assert_allclose(yaw, np.pi / 2, atol=1e-9)
    yaw0, _ = course_over_ground(t, np.zeros((100, 3)))
    np.testing.assert_array_equal(yaw0, 0.0)


def test_gps_trajectory_frames_and_noisy_heading() -> None:
    t, p, heading = _circle(n=600)
    noisy = simulate_gps(_fixes(p), GpsParams(), np.random.default_rng(11))
    traj = gps_trajectory(noisy)
    assert (traj.world, traj.body) == ("level", "imu")
    np.testing.assert_array_equal(traj.p_world_m, noisy.p_enu_m)
    rpy = rpy_from_rot(traj.R_world_body)
    np.testing.assert_allclose(rpy[:, :2], 0.0, atol=1e-12)
    err = wrap_angle(rpy[20:-20, 2] - heading[20:-20])
    assert np.degrees(np.std(err)) < 4.1  # SPS noise, 2 s window, 10 m/s: 3.22 deg


@pytest.mark.kitti
def test_gps_trajectory_yaw_on_drive_0020(kitti_root) -> None:
    from tests.core.test_imu import load_raw

    d = load_raw(kitti_root, "2011_09_30", "0020")
    traj = gps_trajectory(simulate_gps(d.gps, GpsParams(), np.random.default_rng(0)))
    yaw_gt = rpy_from_rot(d.ground_truth.R_world_body)[:, 2]
    err = np.degrees(wrap_angle(rpy_from_rot(traj.R_world_body)[:, 2] - yaw_gt))
    assert np.median(np.abs(err)) < 2.5  # 1.96 deg


def test_drop_fixes_at() -> None:
    from odofuse.core.gnss import drop_fixes_at

    t = np.arange(6) * 0.1
    fixes = GpsFixes(t, np.tile([49.0, 8.4, 100.0], (6, 1)), np.arange(18.0).reshape(6, 3))
    out = drop_fixes_at(fixes, t[[0, 1, 4]])
    np.testing.assert_array_equal(out.t_s, t[[2, 3, 5]])
    np.testing.assert_array_equal(out.p_enu_m, fixes.p_enu_m[[2, 3, 5]])
    assert len(drop_fixes_at(fixes, np.array([9.9]))) == 6


def test_simulate_defaults_to_the_datasets_whose_fixes_are_truth() -> None:
    """``gps.simulate=null``: noise for KITTI and the synthetic drives, none for a bag or an
    NMEA log; an explicit value wins."""
    assert [resolve_simulate(None, k) for k in ("kitti_raw", "kitti_odometry", "synthetic",
                                                 "rosbag")] == [True, True, True, False]
    assert resolve_simulate(None, "kitti_raw", from_nmea=True) is False
    assert resolve_simulate(False, "kitti_raw") is False
    assert resolve_simulate(True, "rosbag", from_nmea=True) is True


def test_recorded_fixes_pass_through_but_outages_apply() -> None:
    """Recorded fixes are returned unchanged (covariances kept); only the outage windows
    remove fixes."""
    t = np.arange(10) * 0.5
    p = np.random.default_rng(0).normal(size=(10, 3))
    cov = np.tile(np.eye(3), (10, 1, 1)) * np.arange(1, 11)[:, None, None]
    fixes = GpsFixes(t, np.tile(_LLA0, (10, 1)), p, cov)
    out = recorded_gps(fixes, GpsParams(sigma_m=5.0))
    assert np.array_equal(out.p_enu_m, p) and np.array_equal(out.cov_enu_m2, cov)
    cut = recorded_gps(fixes, GpsParams(outages_s=((1.0, 2.5),)))
    assert cut.t_s.tolist() == [0.0, 0.5, 2.5, 3.0, 3.5, 4.0, 4.5]
    assert np.array_equal(cut.cov_enu_m2[:, 0, 0], [1, 2, 6, 7, 8, 9, 10])
    with pytest.raises(ConfigError, match="gps.nmea_on_bad_sentence"):
        GpsParams(nmea_on_bad_sentence="drop")
