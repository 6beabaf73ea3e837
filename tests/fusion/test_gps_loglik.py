"""The joint filter's GPS innovation log-likelihood (``info["gps_loglik"]``).

It is what ``fusion.joint.motion.pos_rw_m_per_sqrt_s`` was calibrated by
(``benchmarks/bench_drives.py``): these tests check that it is the Gaussian log-likelihood of
the innovations, and that its maximum over the random-walk figure finds the figure the data
were drawn with.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import multivariate_normal

from odofuse.core.types import GpsFixes
from odofuse.fusion import JointParams, run_joint
from odofuse.fusion.inputs import FusionInputs
from odofuse.fusion.joint import GpsUpdate, InitialPrior, MotionNoise, Smoother
from tests.fusion import synth

IMU_GPS = frozenset({"imu", "gps"})


def _wandering_gps(drive: synth.Drive, rng: np.random.Generator, rw_mps: float,
                   sigma_m: float) -> GpsFixes:
    """Fixes = truth + a 3-D random walk (``rw_mps`` m/sqrt(s)) + white noise."""
    t = drive.truth.t_s
    dt = np.diff(t, prepend=t[0])
    walk = np.cumsum(rng.standard_normal((len(t), 3)) * rw_mps * np.sqrt(dt)[:, None], axis=0)
    p = drive.truth.p_world_m + walk + rng.standard_normal((len(t), 3)) * sigma_m
    return GpsFixes(t, np.zeros((len(t), 3)), p)


def _inputs(drive: synth.Drive, gps: GpsFixes, sigma_m: float) -> FusionInputs:
    return FusionInputs(drive.truth.t_s, synth.true_init(drive), synth.sigmas(gps_m=sigma_m),
                        imu=drive.imu, gps=gps)


def test_loglik_of_the_first_fix_is_its_gaussian_density() -> None:
    drive = synth.circle_drive(n=2)
    rng = np.random.default_rng(3)
    gps = _wandering_gps(drive, rng, 0.0, 1.5)
    params = JointParams(gps=GpsUpdate(gate_prob=1.0), smoother=Smoother(enabled=False),
                         prior=InitialPrior(pos_sigma_m=4.0))
    first = GpsFixes(gps.t_s[:1], gps.lla_deg_deg_m[:1], gps.p_enu_m[:1])
    res = run_joint(_inputs(drive, first, 1.5), params, IMU_GPS)
    S = np.diag(np.full(3, 4.0**2) + (1.5 * np.array([1.0, 1.0, params.gps.vertical_factor]))**2)
    r = gps.p_enu_m[0] - drive.truth.p_world_m[0]
    assert np.isclose(res.info["gps_loglik"], multivariate_normal(np.zeros(3), S).logpdf(r),
                      rtol=1e-12, atol=1e-12)


def test_loglik_peaks_at_the_random_walk_the_fixes_were_drawn_with() -> None:
    drive = synth.circle_drive(n=3000)
    rng = np.random.default_rng(5)
    true_rw = 0.2
    gps = _wandering_gps(drive, rng, true_rw, 1.0)
    grid = [0.02, 0.05, 0.1, 0.2, 0.4, 0.8]
    ll = [run_joint(_inputs(drive, gps, 1.0),
                    JointParams(motion=MotionNoise(pos_rw_m_per_sqrt_s=q),
                                gps=GpsUpdate(vertical_factor=1.0),
                                smoother=Smoother(enabled=False)),
                    IMU_GPS).info["gps_loglik"] for q in grid]
    assert grid[int(np.argmax(ll))] == true_rw, dict(zip(grid, np.round(ll, 1)))
