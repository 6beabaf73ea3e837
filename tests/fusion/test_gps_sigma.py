"""The GPS noise of the joint filter: per-fix stated covariances, and the sigma estimated
from the innovations where the fixes state none."""

from __future__ import annotations

import numpy as np
import pytest

from odofuse.core.types import GpsFixes
from odofuse.errors import FusionError
from odofuse.fusion import JointParams, run_joint
from odofuse.fusion.gps_sigma import estimate_gps_sigma, maximise_loglik
from odofuse.fusion.inputs import FusionInputs, align_gps_cov
from odofuse.fusion.joint import GpsUpdate
from tests.fusion import synth

IMU_GPS = frozenset({"imu", "gps"})
VERTICAL = JointParams().gps.vertical_factor


def _fixes(drive: synth.Drive, sigma_m: float, seed: int,
           cov: np.ndarray | None = None) -> GpsFixes:
    """Truth + white noise of per-axis std ``sigma_m`` (vertical: the filter's factor)."""
    rng = np.random.default_rng(seed)
    t = drive.truth.t_s
    p = drive.truth.p_world_m + rng.standard_normal((len(t), 3)) * sigma_m * np.array(
        [1.0, 1.0, VERTICAL])
    return GpsFixes(t, np.zeros((len(t), 3)), p, cov)


def _inputs(drive: synth.Drive, gps: GpsFixes, sigma_m: float | None = 1.5) -> FusionInputs:
    sig = {} if sigma_m is None else {"gps": synth.sigmas(gps_m=sigma_m)["gps"]}
    return FusionInputs(drive.truth.t_s, synth.true_init(drive), sig, imu=drive.imu, gps=gps)


def test_search_finds_the_maximum_of_a_known_curve() -> None:
    """Grid plus Brent find the peak of a smooth log-likelihood to 1 %, and say when the
    peak lies at the end of the range."""
    est = maximise_loglik(lambda s: -(np.log(s) - np.log(2.7)) ** 2)
    assert abs(est.sigma_m / 2.7 - 1.0) < 0.01 and not est.at_bound
    assert len(est.sigmas_m) == len(est.logliks) > 9
    edge = maximise_loglik(lambda s: -s, 0.5, 8.0)
    assert edge.at_bound and edge.sigma_m == pytest.approx(0.5, rel=0.02)
    assert "bound" in edge.detail()
    with pytest.raises(FusionError, match="not finite"):
        maximise_loglik(lambda s: float("nan"))


def test_estimated_sigma_recovers_the_noise_of_the_fixes() -> None:
    """On a drive whose fixes carry white noise of 2 m per axis, the maximum-likelihood
    sigma is within 3 % of it (measured: 1.8 %, 0.3 %, 1.0 % for seeds 0-2)."""
    drive = synth.circle_drive(n=500)
    est = estimate_gps_sigma(_inputs(drive, _fixes(drive, 2.0, seed=0), None),
                             JointParams(), IMU_GPS)
    assert abs(est.sigma_m / 2.0 - 1.0) < 0.03, est.detail()
    assert not est.at_bound


def test_stated_covariance_equal_to_the_sigma_changes_nothing() -> None:
    """A fix stating the covariance the filter's sigma gives is fused exactly as without."""
    drive = synth.circle_drive(n=120)
    R = np.diag((1.5 * np.array([1.0, 1.0, VERTICAL])) ** 2)
    plain = _fixes(drive, 1.5, seed=1)
    stated = GpsFixes(plain.t_s, plain.lla_deg_deg_m, plain.p_enu_m, np.tile(R, (120, 1, 1)))
    a = run_joint(_inputs(drive, plain), JointParams(), IMU_GPS)
    b = run_joint(_inputs(drive, stated), JointParams(), IMU_GPS)
    assert np.allclose(a.trajectory.T_world_body, b.trajectory.T_world_body, atol=1e-9)
    assert a.info["gps_loglik"] == pytest.approx(b.info["gps_loglik"], rel=1e-12)


def test_fix_with_a_huge_covariance_has_no_effect() -> None:
    """A fix 60 m off that states a 10 km std moves the track by 2e-8 m at most (measured
    1.1e-8 m, about 60 m times the variance ratio): it is weighed by its own covariance,
    not by the filter's sigma, which pulls the track 1.3 m towards it."""
    drive = synth.circle_drive(n=120)
    base = _fixes(drive, 1.0, seed=2)
    k = 60
    p = base.p_enu_m.copy()
    p[k] += [50.0, -30.0, 10.0]
    cov = np.tile(np.diag([1.0, 1.0, VERTICAL**2]), (120, 1, 1))
    cov[k] = np.eye(3) * 1e8
    off = GpsFixes(base.t_s, base.lla_deg_deg_m, p, cov)
    without = base.slice(np.arange(120) != k)
    params = JointParams(gps=GpsUpdate(gate_prob=1.0))  # no gate: only the noise weighs the fix
    a = run_joint(_inputs(drive, off, 1.0), params, IMU_GPS)
    b = run_joint(_inputs(drive, without, 1.0), params, IMU_GPS)
    d = np.linalg.norm(a.trajectory.p_world_m - b.trajectory.p_world_m, axis=1)
    assert d.max() < 2e-8
    scalar = run_joint(_inputs(drive, GpsFixes(off.t_s, off.lla_deg_deg_m, p), 1.0), params,
                       IMU_GPS)
    assert np.linalg.norm(scalar.trajectory.p_world_m[k] - b.trajectory.p_world_m[k]) > 1.0


def test_zero_covariance_means_not_stated() -> None:
    """A receiver that does not know its covariance states zeros: such fixes get NaN (the
    filter's sigma), the others their own; no stated covariance at all gives None."""
    t = np.arange(4) * 0.1
    cov = np.zeros((4, 3, 3))
    cov[1] = np.eye(3) * 4.0
    gps = GpsFixes(t, np.zeros((4, 3)), np.zeros((4, 3)), cov)
    out = align_gps_cov(t, gps)
    assert out is not None and np.isnan(out[[0, 2, 3]]).all() and np.allclose(out[1], 4 * np.eye(3))
    assert align_gps_cov(t, GpsFixes(t, np.zeros((4, 3)), np.zeros((4, 3)), np.zeros((4, 3, 3)))) \
        is None
    assert align_gps_cov(t, GpsFixes(t, np.zeros((4, 3)), np.zeros((4, 3)))) is None
