"""IMU samples that average n logged records (``ImuSamples.records_per_sample``:
``dataset.step`` n on KITTI, a bag's IMU on the camera's clock): the joint filter's gyro
end-sample weight stays one record's (odofuse.fusion.joint.prior.eskf_params), so the attitude
lags the rates by the same seconds at every step."""

from __future__ import annotations

import numpy as np
import pytest

from odofuse.core.geometry import so3_log
from odofuse.core.types import ImuSamples
from odofuse.data.loaders.frame_imu import interval_means
from odofuse.errors import OdofuseError
from odofuse.fusion import JointParams
from odofuse.fusion.joint import JointFilter
from odofuse.fusion.joint.prior import eskf_params
from odofuse.fusion.joint.settings import Nhc, Zupt
from tests.fusion import synth


def test_a_sample_of_n_records_gets_one_records_end_weight() -> None:
    params = JointParams()
    w = params.imu.gyro_end_weight
    assert eskf_params(params, use_vo=False).gyro_end_weight == w
    assert eskf_params(params, use_vo=False, records_per_sample=3).gyro_end_weight == (
        pytest.approx(1.0 - (1.0 - w) / 3))
    # with VO the gyro takes the end sample, which an interval mean integrates exactly
    assert eskf_params(params, use_vo=True, records_per_sample=3).gyro_end_weight == 1.0


def _yaw_rad(t_s: np.ndarray, rate_radps: np.ndarray, records_per_sample: int,
             t_from_s: float) -> float:
    """Yaw turned from ``t_from_s`` to the last sample by IMU-only propagation."""
    init = synth.inputs(synth.circle_drive(n=10), np.random.default_rng(0)).init
    params = JointParams(nhc=Nhc(enabled=False), zupt=Zupt(enabled=False))  # rates alone
    filt = JointFilter(init, params, use_imu=True, use_vo=False, use_gps=False,
                       imu_records_per_sample=records_per_sample)
    accel = np.array([0.0, 0.0, 9.81])
    R_from = None
    for t, r in zip(t_s, rate_radps):
        filt.step(float(t), accel, np.array([0.0, 0.0, r]))
        if abs(t - t_from_s) < 1e-9:
            R_from = filt.kf.R.copy()
    assert R_from is not None
    return float(so3_log(R_from.T @ filt.kf.R)[2])


def test_the_attitude_lags_the_rates_by_the_same_seconds_at_every_step() -> None:
    # a yaw rate ramping at 0.05 rad/s^2; each 10 Hz record is its mean over the 0.1 s
    # before it, as KITTI's synced OXTS rates are
    t_rec = np.round(np.arange(0.0, 6.0 + 1e-9, 0.1), 9)
    rate_rec = 0.05 * (t_rec - 0.05)
    yaw = {}
    for step in (1, 2, 3):
        idx = np.arange(0, len(t_rec), step)
        yaw[step] = _yaw_rad(t_rec[idx], interval_means(rate_rec[:, None], idx)[:, 0], step,
                             t_from_s=0.6)
    # the record-level trapezoid: the integral of the rate 0.05 s before (half a record)
    assert yaw[1] == pytest.approx(0.05 * ((6.0**2 - 0.6**2) / 2 - 0.05 * 5.4), rel=1e-9)
    assert yaw[2] == pytest.approx(yaw[1], rel=1e-9)
    assert yaw[3] == pytest.approx(yaw[1], rel=1e-9)
    # the weight of one sample instead of one record lags a whole interval's half: at step 3
    # 0.1 s more, 0.05 rad/s^2 x 0.1 s x 5.4 s = 0.027 rad of yaw less
    idx = np.arange(0, len(t_rec), 3)
    lagged = _yaw_rad(t_rec[idx], interval_means(rate_rec[:, None], idx)[:, 0], 1, 0.6)
    assert yaw[1] - lagged == pytest.approx(0.05 * 0.1 * 5.4, rel=1e-6)


def test_records_per_sample_must_be_a_positive_integer() -> None:
    t, z = np.arange(3.0), np.zeros((3, 3))
    assert ImuSamples(t, z, z).records_per_sample == 1
    assert ImuSamples(t, z, z, np.int64(3)).records_per_sample == 3
    for bad in (0, 1.5, True):
        with pytest.raises(OdofuseError, match="records_per_sample"):
            ImuSamples(t, z, z, bad)
