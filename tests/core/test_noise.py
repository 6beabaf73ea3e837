"""Sensor-error processes and datasheet conversions (odofuse.core.noise)."""

from __future__ import annotations

import numpy as np
import pytest

from odofuse.core.noise import (
    IMU_GRADES,
    chi2_quantile,
    deg_per_h_to_radps,
    deg_per_sqrt_h_to_rad_per_sqrt_s,
    density_to_sample_std,
    gauss_markov,
    imu_errors,
    imu_grade,
    milli_g_to_mps2,
    mps_per_sqrt_h_to_mps2_per_sqrt_hz,
)
from odofuse.errors import ConfigError


def test_unit_conversions() -> None:
    # 0.2 deg/sqrt(h) = 0.2 * pi/180 rad / sqrt(3600 s)
    assert deg_per_sqrt_h_to_rad_per_sqrt_s(0.2) == pytest.approx(5.8178e-5, rel=1e-4)
    assert deg_per_sqrt_h_to_rad_per_sqrt_s(60.0) == pytest.approx(np.pi / 180)
    assert deg_per_h_to_radps(3600.0) == pytest.approx(np.pi / 180)
    assert deg_per_h_to_radps(2.0) == pytest.approx(9.6963e-6, rel=1e-4)
    assert mps_per_sqrt_h_to_mps2_per_sqrt_hz(0.029) == pytest.approx(4.8333e-4, rel=1e-4)
    assert milli_g_to_mps2(1000.0) == pytest.approx(9.80665)
    assert density_to_sample_std(0.01, 0.01) == pytest.approx(0.1)
    with pytest.raises(ConfigError):
        density_to_sample_std(0.01, 0.0)


def test_grade_table_is_ordered_by_quality() -> None:
    rt, tac, con = (IMU_GRADES[k] for k in ("oxts_rt3003", "tactical_mems", "consumer_mems"))
    for attr in ("gyro_density_radps_per_sqrt_hz", "accel_density_mps2_per_sqrt_hz",
                 "gyro_bias_instability_radps", "accel_bias_instability_mps2"):
        assert getattr(rt, attr) < getattr(tac, attr) < getattr(con, attr), attr
    with pytest.raises(ConfigError, match=r"dataset\.synthetic\.imu\.grade: unknown IMU grade"):
        imu_grade("mems9000")


@pytest.mark.parametrize("seed", [0, 1])
def test_gauss_markov_std_and_autocorrelation(seed: int) -> None:
    dt, tau, sigma = 0.1, 5.0, np.array([2.0, 0.5])
    t = np.arange(100000) * dt  # 2000 tau
    x = gauss_markov(t, sigma, tau, np.random.default_rng(seed), dims=2)
    np.testing.assert_allclose(x.std(axis=0), sigma, rtol=0.06)
    for lag in (1, 10, 50, 100):
        rho = [np.corrcoef(x[:-lag, i], x[lag:, i])[0, 1] for i in range(2)]
        np.testing.assert_allclose(rho, np.exp(-lag * dt / tau), atol=0.05)


def test_gauss_markov_on_uneven_times_and_seeded() -> None:
    rng = np.random.default_rng(2)
    t = np.cumsum(rng.uniform(0.05, 0.15, 50000))
    tau = 2.0
    x = gauss_markov(t, 1.0, tau, np.random.default_rng(3))[:, 0]
    np.testing.assert_array_equal(x, gauss_markov(t, 1.0, tau, np.random.default_rng(3))[:, 0])
    # E[x_k x_{k+1}] = exp(-(t_{k+1} - t_k) / tau): regress the products on the weights
    w = np.exp(-np.diff(t) / tau)
    assert np.mean(x[:-1] * x[1:]) == pytest.approx(np.mean(w), abs=0.03)
    assert x.std() == pytest.approx(1.0, rel=0.06)
    with pytest.raises(ConfigError, match="tau_s"):
        gauss_markov(t, 1.0, 0.0, rng)


def test_imu_errors_white_part_and_bias_walk() -> None:
    g = IMU_GRADES["consumer_mems"]
    t = np.arange(36000) * 0.1  # an hour at 10 Hz
    da, dg = imu_errors(t, g, 600.0, np.random.default_rng(0))
    for err, density in ((da, g.accel_density_mps2_per_sqrt_hz),
                         (dg, g.gyro_density_radps_per_sqrt_hz)):
        white = np.std(np.diff(err, axis=0)) / np.sqrt(2)
        assert white == pytest.approx(density_to_sample_std(density, 0.1), rel=0.05)
    # the slow part (10 s means) wanders by about the bias instability over the hour
    slow = dg.reshape(-1, 100, 3).mean(axis=1)
    drift = slow - slow.mean(axis=0)
    assert 0.3 * g.gyro_bias_instability_radps < drift.std() < 3 * g.gyro_bias_instability_radps


def test_chi2_quantile_equals_scipy_stats_and_refuses_bad_arguments() -> None:
    from scipy.stats import chi2

    from odofuse.errors import ConfigError

    for prob in (0.5, 0.9, 0.99, 0.9999):
        for dof in (1, 2, 3, 6):
            assert chi2_quantile(prob, dof) == pytest.approx(chi2.ppf(prob, dof), rel=1e-14)
    for prob, dof in ((0.0, 3), (1.0, 3), (0.9, 0)):
        with pytest.raises(ConfigError, match="chi2_quantile"):
            chi2_quantile(prob, dof)
