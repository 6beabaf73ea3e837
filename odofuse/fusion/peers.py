"""Peer estimators on the same inputs and sigmas: filterpy EKF and UKF, optional GTSAM graph.

EKF / UKF: a planar unicycle ``x = [east_m, north_m, up_m, yaw_rad, speed_mps]`` driven by
the IMU's forward acceleration and yaw rate (both levelled with the IMU dead-reckoning
attitude when ``inputs.imu_track`` is given: ``a_fwd = f_x - g R[2, 0]``, yaw rate
``(R w)_z``). Updates: GPS position (chi-square gated, as in the joint filter) and, with
vision, the VO forward speed ``|t_rel| / dt``. Without an IMU the yaw rate comes from the
VO yaw increments (if any) and a larger process noise carries the speed changes. Height is
a random walk fed by GPS.

The filters are filterpy's ``ExtendedKalmanFilter`` (``predict_x`` overridden for the
nonlinear motion) and ``UnscentedKalmanFilter`` with ``MerweScaledSigmaPoints`` and a
circular mean / wrapped residual for the yaw.

GTSAM (optional, ``pip install odofuse[gtsam]``): a Pose3 factor graph with the IMU
dead-reckoning and VO increments as between factors and GPS fixes as ``GPSFactor``s,
solved in batch with Levenberg-Marquardt (a smoother, not a filter).
"""

from __future__ import annotations

import functools
import time
from dataclasses import dataclass, fields
from types import ModuleType

import numpy as np

from odofuse.core.checks import all_of, at_least, between, check, finite
from odofuse.core.geometry import make_T, rot_z, wrap_angle
from odofuse.core.noise import chi2_quantile
from odofuse.core.types import Trajectory
from odofuse.errors import ConfigError, FusionError
from odofuse.fusion.inputs import FusionInputs, align_gps
from odofuse.fusion.result import FusionResult

__all__ = ["PeerParams", "run_ekf", "run_ukf", "GtsamParams", "run_gtsam"]

_YAW, _SPEED = 3, 4


@dataclass(frozen=True)
class PeerParams:
    """Planar EKF/UKF settings.

    Attributes
    ----------
    gravity_mps2 : gravity magnitude used to level the forward acceleration.
    accel_noise_mps2, yaw_rate_noise_radps : control noise (per sample, std).
    no_imu_accel_noise_mps2, no_imu_yaw_rate_noise_radps : the same without an IMU (zero
        controls: the noise carries the motion).
    up_rw_mps : random walk of the height (m per sqrt(s)).
    init_yaw_sigma_rad, init_speed_sigma_mps : initial stds (position: the GPS sigma).
    gps_gate_prob : chi-square gate (3 dof); 1.0 disables. gps_vertical_factor : up sigma /
        horizontal sigma. ukf_alpha, ukf_beta, ukf_kappa : Merwe sigma-point parameters.
    """

    gravity_mps2: float = 9.81
    accel_noise_mps2: float = 0.5
    yaw_rate_noise_radps: float = 0.01
    up_rw_mps: float = 0.3
    no_imu_accel_noise_mps2: float = 2.0
    no_imu_yaw_rate_noise_radps: float = 0.3
    init_yaw_sigma_rad: float = 0.1
    init_speed_sigma_mps: float = 1.0
    gps_gate_prob: float = 0.9999
    gps_vertical_factor: float = 1.5
    ukf_alpha: float = 0.1
    ukf_beta: float = 2.0
    ukf_kappa: float = 0.0

    def __post_init__(self) -> None:
        rules = {f.name: all_of(finite(), at_least(0.0)) for f in fields(self)}
        rules.update(ukf_kappa=finite(), gps_gate_prob=between(0.0, 1.0, open_lo=True))
        check(self, "fusion.peer", **rules)


def _controls(inputs: FusionInputs, sensors: frozenset[str], g: float) -> np.ndarray:
    """(N-1, 2) forward acceleration (m/s^2) and yaw rate (rad/s) per frame interval.

    IMU: trapezoid of the levelled samples, less the biases IMU alone subtracted
    (``inputs.imu_bias``). Without IMU but with vision: zero acceleration and the VO yaw
    increment over the interval (0 where the pair failed). Else zeros.
    """
    if "imu" not in sensors:
        u = np.zeros((inputs.n - 1, 2))
        if "vision" in sensors:
            R = inputs.vo_T_imuprev_imucurr()[:, :3, :3]
            ok = ~np.asarray(inputs.vo_failed, bool)
            u[ok, 1] = np.arctan2(R[ok, 1, 0], R[ok, 0, 0]) / np.diff(inputs.t_s)[ok]
        return u
    assert inputs.imu is not None  # _setup checked it
    f, w = inputs.imu.accel_mps2, inputs.imu.gyro_radps
    if inputs.imu_bias is not None:
        f, w = f - inputs.imu_bias.accel_mps2, w - inputs.imu_bias.gyro_radps
    if inputs.imu_track is None:
        u = np.stack([f[:, 0], w[:, 2]], axis=1)
    else:
        R = inputs.imu_track.R_world_body
        u = np.stack([f[:, 0] - g * R[:, 2, 0], np.einsum("nj,nj->n", R[:, 2, :], w)], axis=1)
    return 0.5 * (u[:-1] + u[1:])


def _motion(x: np.ndarray, dt: float, u: np.ndarray) -> np.ndarray:
    """Unicycle step with controls ``u = (a_fwd, yaw_rate)`` (midpoint heading)."""
    yaw_mid = x[_YAW] + 0.5 * u[1] * dt
    s_mid = x[_SPEED] + 0.5 * u[0] * dt
    out = x.copy()
    out[0] += s_mid * np.cos(yaw_mid) * dt
    out[1] += s_mid * np.sin(yaw_mid) * dt
    out[_YAW] = wrap_angle(x[_YAW] + u[1] * dt)
    out[_SPEED] = x[_SPEED] + u[0] * dt
    return out


def _motion_jacobian(x: np.ndarray, dt: float, u: np.ndarray) -> np.ndarray:
    yaw_mid = x[_YAW] + 0.5 * u[1] * dt
    s_mid = x[_SPEED] + 0.5 * u[0] * dt
    F = np.eye(5)
    F[0, _YAW] = -s_mid * np.sin(yaw_mid) * dt
    F[1, _YAW] = s_mid * np.cos(yaw_mid) * dt
    F[0, _SPEED] = np.cos(yaw_mid) * dt
    F[1, _SPEED] = np.sin(yaw_mid) * dt
    return F


def _Q(x: np.ndarray, dt: float, p: PeerParams, noise: tuple[float, float]) -> np.ndarray:
    """Control noise mapped into the state, plus the height random walk."""
    G = np.zeros((5, 2))
    yaw = x[_YAW]
    G[0, 0], G[1, 0] = 0.5 * np.cos(yaw) * dt * dt, 0.5 * np.sin(yaw) * dt * dt
    G[0, 1], G[1, 1] = -0.5 * x[_SPEED] * np.sin(yaw) * dt * dt, 0.5 * x[_SPEED] * np.cos(
        yaw) * dt * dt
    G[_SPEED, 0], G[_YAW, 1] = dt, dt
    Q = G @ np.diag(np.asarray(noise) ** 2) @ G.T
    Q[2, 2] += p.up_rw_mps**2 * dt
    return Q


def _h_pos(x: np.ndarray) -> np.ndarray:
    return x[:3]


def _H_pos(x: np.ndarray) -> np.ndarray:
    H = np.zeros((3, 5))
    H[:, :3] = np.eye(3)
    return H


def _h_speed(x: np.ndarray) -> np.ndarray:
    return x[_SPEED:_SPEED + 1]


def _H_speed(x: np.ndarray) -> np.ndarray:
    H = np.zeros((1, 5))
    H[0, _SPEED] = 1.0
    return H


@functools.cache
def _planar_ekf_class() -> type:
    """filterpy's EKF with the nonlinear unicycle prediction (filterpy, which imports
    ``scipy.stats``, is imported on first use, not with the package)."""
    from filterpy.kalman import ExtendedKalmanFilter

    class _PlanarEKF(ExtendedKalmanFilter):  # type: ignore[misc]  # filterpy is untyped
        x: np.ndarray

        def __init__(self) -> None:
            super().__init__(dim_x=5, dim_z=3)
            self.dt = 0.1

        def predict_x(self, u: np.ndarray | float = 0) -> None:
            self.x = _motion(self.x, self.dt, np.asarray(u, float))

    return _PlanarEKF


def _x_mean(sigmas: np.ndarray, Wm: np.ndarray) -> np.ndarray:
    x = Wm @ sigmas
    x[_YAW] = np.arctan2(Wm @ np.sin(sigmas[:, _YAW]), Wm @ np.cos(sigmas[:, _YAW]))
    return x


def _x_residual(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    d = a - b
    d[_YAW] = wrap_angle(d[_YAW])
    return d


@dataclass
class _Setup:
    x0: np.ndarray
    P0: np.ndarray
    u: np.ndarray
    z_gps: np.ndarray | None
    R_gps: np.ndarray | None
    speed_vo: np.ndarray | None
    R_vo: np.ndarray | None
    gate: float | None
    noise: tuple[float, float]


def _setup(inputs: FusionInputs, p: PeerParams, sensors: frozenset[str]) -> _Setup:
    missing = sensors - inputs.available()
    if missing:
        raise FusionError(f"peer filter: sensors {sorted(missing)} requested but absent")
    if "imu" in sensors and inputs.imu is None:
        raise FusionError("peer filter: needs raw IMU samples (inputs.imu)")
    R0 = np.asarray(inputs.init.R_level_imu, float)
    v0 = np.asarray(inputs.init.v_level_mps, float)
    yaw0 = float(np.arctan2(R0[1, 0], R0[0, 0]))
    x0 = np.r_[np.asarray(inputs.init.p_level_m, float), yaw0, float(R0[:, 0] @ v0)]
    s_gps = float(inputs.sigma("gps").position_m) if "gps" in sensors else 1.0
    P0 = np.diag([s_gps**2, s_gps**2, (s_gps * p.gps_vertical_factor) ** 2,
                  p.init_yaw_sigma_rad**2, p.init_speed_sigma_mps**2])
    z_gps = R_gps = speed = R_vo = None
    if "gps" in sensors:
        z_gps = align_gps(inputs.t_s, inputs.gps)
        R_gps = np.diag(np.array([1.0, 1.0, p.gps_vertical_factor]) ** 2 * s_gps**2)
    if "vision" in sensors:
        T = inputs.vo_T_imuprev_imucurr()
        t = T[:, :3, 3]
        speed = np.sign(t[:, 0]) * np.linalg.norm(t, axis=1) / np.diff(inputs.t_s)
        speed[np.asarray(inputs.vo_failed, bool)] = np.nan
        s_vo = float(inputs.sigma("vision").position_m) / float(np.median(np.diff(inputs.t_s)))
        R_vo = np.array([[s_vo**2]])
    gate = None if p.gps_gate_prob >= 1.0 else chi2_quantile(p.gps_gate_prob, 3)
    noise = ((p.accel_noise_mps2, p.yaw_rate_noise_radps) if "imu" in sensors
             else (p.no_imu_accel_noise_mps2,
                   p.yaw_rate_noise_radps if "vision" in sensors
                   else p.no_imu_yaw_rate_noise_radps))
    return _Setup(x0, P0, _controls(inputs, sensors, p.gravity_mps2), z_gps, R_gps,
                  speed, R_vo, gate, noise)


def _gps_ok(z: np.ndarray, x: np.ndarray, P: np.ndarray, R: np.ndarray, gate: float | None
            ) -> bool:
    if gate is None:
        return True
    r = z - x[:3]
    return float(r @ np.linalg.solve(P[:3, :3] + R, r)) <= gate


def _pos_att_cov(P: np.ndarray) -> np.ndarray:
    """(N, 6, 6) ``[position, attitude error]`` covariance from the (N, 5, 5) state
    covariance: the yaw is the attitude error about the level z axis; roll and pitch, which
    the planar model does not estimate (it outputs 0), get no stated variance."""
    out = np.zeros((len(P), 6, 6))
    idx = [0, 1, 2, _YAW]
    out[np.ix_(range(len(P)), [0, 1, 2, 5], [0, 1, 2, 5])] = P[:, idx][:, :, idx]
    return out


def _result(inputs: FusionInputs, X: np.ndarray, P: np.ndarray, spread: np.ndarray,
            rejected: int, name: str, sensors: frozenset[str], t0: float) -> FusionResult:
    T = make_T(rot_z(X[:, _YAW]), X[:, :3])
    info = {"estimator": name, "sensors": sorted(sensors), "state": X,
            "state_names": ["east_m", "north_m", "up_m", "yaw_rad", "speed_mps"],
            "orientation": "yaw only (roll = pitch = 0)", "smoothed": False,
            "seconds": time.perf_counter() - t0}
    return FusionResult(Trajectory(inputs.t_s, T, world="level", body="imu"), spread, rejected,
                        info, pos_att_cov=_pos_att_cov(P))


def run_ekf(
    inputs: FusionInputs, params: PeerParams | None = None,
    sensors: frozenset[str] | None = None, rng: np.random.Generator | None = None,
) -> FusionResult:
    """filterpy EKF peer (deterministic: ``rng`` unused). See the module docstring."""
    del rng
    p = params or PeerParams()
    sensors = inputs.available() if sensors is None else frozenset(sensors)
    t0 = time.perf_counter()
    s = _setup(inputs, p, sensors)
    kf = _planar_ekf_class()()
    kf.x, kf.P = s.x0.copy(), s.P0.copy()
    X, spread, rejected = np.empty((inputs.n, 5)), np.empty(inputs.n), 0
    P = np.empty((inputs.n, 5, 5))
    for k in range(inputs.n):
        if k > 0:
            kf.dt = float(inputs.t_s[k] - inputs.t_s[k - 1])
            u = s.u[k - 1]
            kf.F = _motion_jacobian(kf.x, kf.dt, u)
            kf.Q = _Q(kf.x, kf.dt, p, s.noise)
            kf.predict(u=u)
            if s.speed_vo is not None and np.isfinite(s.speed_vo[k - 1]):
                kf.update(s.speed_vo[k - 1:k], _H_speed, _h_speed, R=s.R_vo)
        if s.z_gps is not None and np.all(np.isfinite(s.z_gps[k])):
            assert s.R_gps is not None  # set with z_gps
            if _gps_ok(s.z_gps[k], kf.x, kf.P, s.R_gps, s.gate):
                kf.update(s.z_gps[k], _H_pos, _h_pos, R=s.R_gps)
            else:
                rejected += 1
        kf.x[_YAW] = wrap_angle(kf.x[_YAW])
        X[k], P[k], spread[k] = kf.x, kf.P, np.sqrt(np.trace(kf.P[:3, :3]))
    return _result(inputs, X, P, spread, rejected, "ekf", sensors, t0)


def run_ukf(
    inputs: FusionInputs, params: PeerParams | None = None,
    sensors: frozenset[str] | None = None, rng: np.random.Generator | None = None,
) -> FusionResult:
    """filterpy UKF peer with Merwe sigma points (deterministic). See the module docstring."""
    del rng
    p = params or PeerParams()
    sensors = inputs.available() if sensors is None else frozenset(sensors)
    t0 = time.perf_counter()
    s = _setup(inputs, p, sensors)
    from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

    points = MerweScaledSigmaPoints(5, alpha=p.ukf_alpha, beta=p.ukf_beta, kappa=p.ukf_kappa,
                                    subtract=_x_residual)
    kf = UnscentedKalmanFilter(dim_x=5, dim_z=3, dt=0.1, hx=_h_pos,
                               fx=lambda x, dt, u: _motion(x, dt, u), points=points,
                               x_mean_fn=_x_mean, residual_x=_x_residual)
    kf.x, kf.P = s.x0.copy(), s.P0.copy()
    X, spread, rejected = np.empty((inputs.n, 5)), np.empty(inputs.n), 0
    P = np.empty((inputs.n, 5, 5))
    for k in range(inputs.n):
        if k > 0:
            dt = float(inputs.t_s[k] - inputs.t_s[k - 1])
            u = s.u[k - 1]
            kf.Q = _Q(kf.x, dt, p, s.noise)
            kf.predict(dt=dt, u=u)
            if s.speed_vo is not None and np.isfinite(s.speed_vo[k - 1]):
                kf.update(s.speed_vo[k - 1:k], R=s.R_vo, hx=_h_speed)
        if s.z_gps is not None and np.all(np.isfinite(s.z_gps[k])):
            assert s.R_gps is not None  # set with z_gps
            if _gps_ok(s.z_gps[k], kf.x, kf.P, s.R_gps, s.gate):
                kf.update(s.z_gps[k], R=s.R_gps, hx=_h_pos)
            else:
                rejected += 1
        X[k], P[k], spread[k] = kf.x, kf.P, np.sqrt(np.trace(kf.P[:3, :3]))
    return _result(inputs, X, P, spread, rejected, "ukf", sensors, t0)


@dataclass(frozen=True)
class GtsamParams:
    """GTSAM graph settings: ``max_iterations`` of Levenberg-Marquardt."""

    max_iterations: int = 50


def _import_gtsam() -> ModuleType:
    try:
        import gtsam  # noqa: PLC0415 - optional dependency, imported lazily
    except ImportError as exc:
        raise ConfigError("estimator 'gtsam' needs the optional GTSAM package: "
                          "pip install odofuse[gtsam]") from exc
    return gtsam


def run_gtsam(
    inputs: FusionInputs, params: GtsamParams | None = None,
    sensors: frozenset[str] | None = None, rng: np.random.Generator | None = None,
) -> FusionResult:
    """Batch Pose3 factor graph (needs ``pip install odofuse[gtsam]``).

    Factors: a prior on the initial pose; between factors from the IMU dead-reckoning
    increments (``sigmas["imu"]``) and the VO relative poses (``sigmas["vision"]``); a
    ``GPSFactor`` per fix (``sigmas["gps"]``). Pose3 tangent order is (rotation, translation).
    """
    del rng
    gtsam = _import_gtsam()
    p = params or GtsamParams()
    sensors = inputs.available() if sensors is None else frozenset(sensors)
    missing = sensors - inputs.available()
    if missing:
        raise FusionError(f"run_gtsam: sensors {sorted(missing)} requested but absent")
    t0 = time.perf_counter()
    n = inputs.n
    graph, values = gtsam.NonlinearFactorGraph(), gtsam.Values()
    diag = gtsam.noiseModel.Diagonal.Sigmas
    T0 = inputs.T_level_imu0()
    graph.add(gtsam.PriorFactorPose3(0, gtsam.Pose3(T0), diag(np.r_[np.full(3, 0.05),
                                                                     np.full(3, 2.0)])))
    guess = None
    if "imu" in sensors and inputs.imu_track is not None:
        s = inputs.sigma("imu")
        noise = diag(np.r_[np.full(3, s.orientation_rad or 0.01), np.full(3, s.position_m)])
        T = inputs.imu_track.T_world_body
        rel = np.linalg.inv(T[:-1]) @ T[1:]
        for k in range(n - 1):
            graph.add(gtsam.BetweenFactorPose3(k, k + 1, gtsam.Pose3(rel[k]), noise))
        guess = T0 @ np.linalg.inv(T[0]) @ T
    if "vision" in sensors:
        s = inputs.sigma("vision")
        noise = diag(np.r_[np.full(3, s.orientation_rad or 0.01), np.full(3, s.position_m)])
        rel = inputs.vo_T_imuprev_imucurr()
        for i in np.flatnonzero(~np.asarray(inputs.vo_failed, bool)):
            graph.add(gtsam.BetweenFactorPose3(int(i), int(i) + 1, gtsam.Pose3(rel[i]), noise))
    if "gps" in sensors:
        z = align_gps(inputs.t_s, inputs.gps)
        s = float(inputs.sigma("gps").position_m)
        noise = diag(np.array([s, s, 1.5 * s]))
        for i in np.flatnonzero(np.all(np.isfinite(z), axis=1)):
            graph.add(gtsam.GPSFactor(int(i), gtsam.Point3(*z[i]), noise))
    if guess is None:
        guess = np.broadcast_to(T0, (n, 4, 4))
    for k in range(n):
        values.insert(k, gtsam.Pose3(guess[k]))
    lm = gtsam.LevenbergMarquardtParams()
    lm.setMaxIterations(int(p.max_iterations))
    result = gtsam.LevenbergMarquardtOptimizer(graph, values, lm).optimize()
    T = np.stack([result.atPose3(k).matrix() for k in range(n)])
    info = {"estimator": "gtsam", "sensors": sorted(sensors), "factors": graph.size(),
            "smoothed": True, "seconds": time.perf_counter() - t0}
    return FusionResult(Trajectory(inputs.t_s, T, world="level", body="imu"), np.zeros(n), 0,
                        info)
