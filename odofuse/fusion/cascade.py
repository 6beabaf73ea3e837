"""The thesis's cascaded particle filters (thesis ch. 6, docs/method.md section 6).

Position model (default ``CascadeParams``): stage 1 predicts particles with the IMU
dead-reckoning increments, weights them by the VO position (VO relative motions of the IMU
chained in the level frame from the initial pose), resamples, and takes the mean (the
"vision+IMU" position); stage 2 predicts from that fused track's increments, weights by GPS,
resamples, takes the mean. Orientation model: predict with the VO relative rotations, weight
by the IMU (dead-reckoned) attitude, resample, mean on SO(3).

Choices the thesis leaves open, made here and configurable:

- Likelihood: Gaussian with the calibrated per-axis sigma of the updating sensor
  (``sigmas[sensor].position_m`` / ``.orientation_rad``), unless ``Stage.update_sigma``.
- Process noise: the predicting sensor's sigma per step, unless ``Stage.predict_sigma``;
  for ``predict="fused"`` the process noise of the stage that made the fused track
  (``CascadeParams.fused_sigma="combined"``: its predict and update sigmas combined as two
  independent estimates, ``(1/s_pred^2 + 1/s_upd^2)^-1/2``).
- Initial cloud: all particles at the initial state plus ``N(0, init_spread)`` (default
  the stage's predict sigma).
- A failed VO pair is replaced by the previous good relative motion (constant velocity) in
  the chained VO track; ``info["vo_pairs_replaced"]`` counts them.
- Stages whose sensors are not in ``sensors`` are dropped (``info["dropped_stages"]``); a
  ``"fused"`` predict then uses the last kept stage's output, or else the track of the
  dropped stage's own predictor (e.g. with {imu, gps} the GPS stage predicts with the IMU).
- Frames without a GPS fix skip the update (weights unchanged, no resampling).
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from odofuse.core.checks import above, all_of, at_least, check, finite, one_of, optional, require
from odofuse.core.geometry import chain_relative, make_T
from odofuse.core.types import Trajectory
from odofuse.errors import ConfigError, FusionError
from odofuse.fusion import pf
from odofuse.fusion.inputs import FusionInputs, align_gps
from odofuse.fusion.result import FusionResult

__all__ = ["Stage", "CascadeParams", "run_cascade"]

_PREDICTORS = ("imu", "vision", "fused")
_UPDATERS = ("vision", "imu", "gps")


@dataclass(frozen=True)
class Stage:
    """One particle-filter stage: predict with one source, weight by another.

    Attributes
    ----------
    predict : ``"imu"``, ``"vision"`` or ``"fused"`` (the previous stage's output).
    update : ``"vision"``, ``"imu"`` or ``"gps"`` (GPS only for position).
    particles : number of particles (> 0).
    predict_sigma, update_sigma : overrides of the process / measurement std (m or rad).
    init_spread : std of the initial cloud (m or rad); None uses the predict sigma.
    """

    predict: str
    update: str
    particles: int = 1000
    predict_sigma: float | None = None
    update_sigma: float | None = None
    init_spread: float | None = None

    def __post_init__(self) -> None:
        sigma = optional(all_of(finite(), at_least(0.0)))
        check(self, "fusion.cascade stage", predict=one_of(*_PREDICTORS),
              update=one_of(*_UPDATERS), particles=above(0), predict_sigma=sigma,
              update_sigma=sigma, init_spread=sigma)

    @property
    def label(self) -> str:
        return f"{self.predict}->{self.update}"

    def sensors(self) -> frozenset[str]:
        """Sensors this stage needs (``"fused"`` needs none itself)."""
        return frozenset({self.update} | ({self.predict} - {"fused"}))


def _stages(value: Iterable[object] | None, key: str) -> tuple[Stage, ...]:
    out = []
    for s in value or ():
        if isinstance(s, Stage):
            out.append(s)
        elif isinstance(s, Mapping):
            out.append(Stage(**dict(s)))
        else:
            raise ConfigError(f"cascade.{key}: each stage must be a Stage or a mapping, got {s!r}")
    return tuple(out)


@dataclass(frozen=True)
class CascadeParams:
    """Cascade configuration (thesis defaults).

    Attributes
    ----------
    position_stages, orientation_stages : the stages in order (Stage or mappings).
    resampling : ``"systematic"``, ``"stratified"``, ``"residual"`` or ``"multinomial"``.
    ess_threshold : resample when ESS < threshold * N; 1.0 resamples every update (thesis).
    fused_sigma : process noise of a ``predict="fused"`` stage: ``"predictor"`` (default)
        the previous stage's own process noise; ``"combined"`` that stage's predict and
        update sigmas combined as two independent estimates (the fused track's increments
        then count as better than either sensor's; on KITTI 06 frames 0-50 with RTK GPS the
        GPS stage lags 0.15-0.2 m behind the fixes for 2 s: 0.13 m RMSE against 0.09 m).
    """

    position_stages: tuple[Stage, ...] = (Stage("imu", "vision", 1000),
                                          Stage("fused", "gps", 1000))
    orientation_stages: tuple[Stage, ...] = (Stage("vision", "imu", 1000),)
    resampling: str = "systematic"
    ess_threshold: float = 1.0
    fused_sigma: str = "predictor"

    def __post_init__(self) -> None:
        object.__setattr__(self, "position_stages", _stages(self.position_stages,
                                                            "position_stages"))
        object.__setattr__(self, "orientation_stages", _stages(self.orientation_stages,
                                                               "orientation_stages"))
        require(all(s.update != "gps" for s in self.orientation_stages),
                "fusion.cascade.orientation_stages: GPS has no orientation to update with")
        pf.get_resampler(self.resampling)
        check(self, "fusion.cascade", fused_sigma=one_of("predictor", "combined"),
              ess_threshold=all_of(finite(), at_least(0.0)))


@dataclass(frozen=True)
class _Tracks:
    """Absolute tracks of each sensor in the level frame (NaN rows: no measurement)."""

    p: dict[str, np.ndarray]
    R: dict[str, np.ndarray]
    vo_replaced: int


def _vo_track(inputs: FusionInputs) -> tuple[np.ndarray, int]:
    T_rel = inputs.vo_T_imuprev_imucurr().copy()
    failed = np.asarray(inputs.vo_failed, bool)
    last = np.eye(4)
    for i in range(len(T_rel)):
        if failed[i]:
            T_rel[i] = last
        else:
            last = T_rel[i]
    return chain_relative(T_rel, inputs.T_level_imu0()), int(failed.sum())


def _tracks(inputs: FusionInputs, sensors: frozenset[str]) -> _Tracks:
    p: dict[str, np.ndarray] = {}
    R: dict[str, np.ndarray] = {}
    replaced = 0
    if "imu" in sensors:
        if inputs.imu_track is None:
            raise FusionError("run_cascade: the cascade needs the IMU dead-reckoning track "
                              "(inputs.imu_track)")
        p["imu"], R["imu"] = inputs.imu_track.p_world_m, inputs.imu_track.R_world_body
    if "vision" in sensors:
        T, replaced = _vo_track(inputs)
        p["vision"], R["vision"] = T[:, :3, 3], T[:, :3, :3]
    if "gps" in sensors:
        p["gps"] = align_gps(inputs.t_s, inputs.gps)
    return _Tracks(p, R, replaced)


def _sigma(inputs: FusionInputs, sensor: str, angular: bool) -> float:
    s = inputs.sigma(sensor)
    value = s.orientation_rad if angular else s.position_m
    if value is None or not np.isfinite(value) or value <= 0:
        what = "orientation_rad" if angular else "position_m"
        raise FusionError(f"run_cascade: sigmas[{sensor!r}].{what} must be > 0, got {value}")
    return float(value)


def _combined(a: float, b: float) -> float:
    if a <= 0 or b <= 0:
        return 0.0
    return float(1.0 / np.sqrt(1.0 / a**2 + 1.0 / b**2))


def _position_stage(z_pred: np.ndarray, z_upd: np.ndarray, s_pred: float, s_upd: float,
                    spread0: float, stage: Stage, p0: np.ndarray, params: CascadeParams,
                    rng: np.random.Generator
                    ) -> tuple[np.ndarray, np.ndarray, int, np.ndarray | None]:
    """One position stage over all frames -> (N, 3) means, (N,) spreads, resample count,
    (N, 3, 3) weighted covariances of the cloud (m^2)."""
    n_p = int(stage.particles)
    parts = p0 + rng.standard_normal((n_p, 3)) * spread0 if spread0 > 0 else np.tile(p0, (n_p, 1))
    w = np.full(n_p, 1.0 / n_p)
    d_pred = np.diff(z_pred, axis=0)
    out, spread = np.empty((len(z_pred), 3)), np.empty(len(z_pred))
    cov = np.empty((len(z_pred), 3, 3))
    n_res = 0
    for k in range(len(z_pred)):
        if k > 0:
            parts = pf.predict(parts, d_pred[k - 1], s_pred, rng)
        if np.all(np.isfinite(z_upd[k])):
            w = pf.normalise_log_weights(np.log(w) + pf.log_likelihood_gaussian(parts, z_upd[k],
                                                                                 s_upd))
            parts, w, done = pf.resample_if_needed(parts, w, rng, params.resampling,
                                                   params.ess_threshold)
            n_res += int(done)
        out[k] = pf.estimate_mean(parts, w)
        spread[k] = pf.position_spread(parts, w)
        d = parts - out[k]
        cov[k] = (d * w[:, None]).T @ d
    return out, spread, n_res, cov


def _orientation_stage(R_pred: np.ndarray, R_upd: np.ndarray, s_pred: float, s_upd: float,
                       spread0: float, stage: Stage, R0: np.ndarray, params: CascadeParams,
                       rng: np.random.Generator
                       ) -> tuple[np.ndarray, np.ndarray, int, np.ndarray | None]:
    """One orientation stage: particles on SO(3), body-frame noise, SO(3) mean (no
    covariance: the fourth value is None)."""
    from scipy.spatial.transform import Rotation

    n_p = int(stage.particles)
    parts = Rotation.from_matrix(np.broadcast_to(R0, (n_p, 3, 3)))
    if spread0 > 0:
        parts = parts * Rotation.from_rotvec(rng.standard_normal((n_p, 3)) * spread0)
    w = np.full(n_p, 1.0 / n_p)
    steps = Rotation.from_matrix(np.swapaxes(R_pred[:-1], -1, -2) @ R_pred[1:])
    out, spread = np.empty((len(R_pred), 3, 3)), np.empty(len(R_pred))
    n_res = 0
    for k in range(len(R_pred)):
        if k > 0:
            parts = parts * steps[k - 1]
            if s_pred > 0:
                parts = parts * Rotation.from_rotvec(rng.standard_normal((n_p, 3)) * s_pred)
        z = Rotation.from_matrix(R_upd[k])
        r = (z.inv() * parts).as_rotvec()
        w = pf.normalise_log_weights(np.log(w) + pf.log_likelihood_gaussian(r, np.zeros(3),
                                                                            s_upd))
        if params.ess_threshold >= 1.0 or pf.effective_sample_size(w) < (
                params.ess_threshold * n_p):
            parts = parts[pf.get_resampler(params.resampling)(w, rng)]
            w = np.full(n_p, 1.0 / n_p)
            n_res += 1
        mean = parts.mean(weights=w)
        out[k] = mean.as_matrix()
        spread[k] = float(np.sqrt(w @ np.sum((mean.inv() * parts).as_rotvec() ** 2, axis=1)))
    return out, spread, n_res, None


def _run_stages(
    stages: tuple[Stage, ...], tracks: dict[str, np.ndarray], sensors: frozenset[str],
    inputs: FusionInputs, params: CascadeParams, angular: bool, rng: np.random.Generator,
    info: dict[str, Any],
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Run the kept stages in order; returns the last output track and its spread."""
    # current_sigma: the process noise a later "fused" stage predicts with
    current, current_sigma, spread = None, None, None
    kind = "orientation" if angular else "position"
    x0 = np.asarray(inputs.init.R_level_imu if angular else inputs.init.p_level_m, float)
    for stage in stages:
        if not stage.sensors() <= sensors:
            info["dropped_stages"].append(f"{kind}:{stage.label}")
            if current is None and stage.predict in tracks:
                # the dropped stage's predictor is the best track so far
                current = tracks[stage.predict]
                current_sigma = _sigma(inputs, stage.predict, angular)
            continue
        if stage.predict == "fused":
            if current is None:
                fallback = next((s for s in ("imu", "vision") if s in tracks), None)
                if fallback is None:
                    info["dropped_stages"].append(f"{kind}:{stage.label} (nothing to predict)")
                    continue
                current, current_sigma = tracks[fallback], _sigma(inputs, fallback, angular)
            z_pred, s_pred = current, current_sigma
        else:
            z_pred, s_pred = tracks[stage.predict], _sigma(inputs, stage.predict, angular)
        s_pred = s_pred if stage.predict_sigma is None else stage.predict_sigma
        assert s_pred is not None  # current_sigma is set with current
        s_upd = (_sigma(inputs, stage.update, angular) if stage.update_sigma is None
                 else stage.update_sigma)
        spread0 = s_pred if stage.init_spread is None else stage.init_spread
        run = _orientation_stage if angular else _position_stage
        current, spread, n_res, cov = run(z_pred, tracks[stage.update], s_pred, s_upd,
                                          spread0, stage, x0, params, rng)
        current_sigma = _combined(s_pred, s_upd) if params.fused_sigma == "combined" else s_pred
        info[f"{kind}_stage_outputs"].append(
            {"stage": stage.label, "particles": int(stage.particles), "track": current,
             "spread": spread, "n_resampled": n_res, "predict_sigma": s_pred,
             "update_sigma": s_upd, "cov_m2": cov})
    return current, spread


def _gps_filled(p: np.ndarray, t_s: np.ndarray) -> np.ndarray:
    ok = np.all(np.isfinite(p), axis=1)
    return np.stack([np.interp(t_s, t_s[ok], p[ok, i]) for i in range(3)], axis=1)


def run_cascade(
    inputs: FusionInputs,
    params: CascadeParams | None = None,
    sensors: frozenset[str] | None = None,
    rng: np.random.Generator | None = None,
) -> FusionResult:
    """Run the cascades over ``inputs`` with ``sensors`` (None: every sensor present).

    Returns
    -------
    FusionResult: position from the last position stage, orientation from the last
    orientation stage (falling back to the IMU track, the VO track, or the initial attitude);
    ``spread_m`` is the final position cloud's spread, ``pos_cov_m2`` its weighted
    covariance (None where no position stage ran; no attitude covariance, so no lever-arm
    term: the orientation particles are not paired with the position ones). ``info`` holds
    each stage's output (``position_stage_outputs[i]["track"]``: (N, 3); orientation: (N, 3,
    3)), the dropped stages and where the position and orientation came from.
    """
    if rng is None:
        raise FusionError("run_cascade: a numpy.random.Generator is required (rng)")
    params = params or CascadeParams()
    sensors = inputs.available() if sensors is None else frozenset(sensors)
    missing = sensors - inputs.available()
    if missing:
        raise FusionError(f"run_cascade: sensors {sorted(missing)} requested but absent")
    t0 = time.perf_counter()
    tr = _tracks(inputs, sensors)
    info: dict[str, Any] = {"estimator": "cascade", "sensors": sorted(sensors), "smoothed": False,
                  "dropped_stages": [],
                  "position_stage_outputs": [], "orientation_stage_outputs": [],
                  "vo_pairs_replaced": tr.vo_replaced}
    p, spread = _run_stages(params.position_stages, tr.p, sensors, inputs, params, False, rng,
                            info)
    info["position_source"] = "cascade" if spread is not None else "single sensor"
    if p is None:
        for s in ("imu", "vision"):
            if s in tr.p:
                p = tr.p[s]
                info["position_source"] = s
                break
        else:
            if "gps" not in tr.p:
                raise FusionError("run_cascade: no sensor to estimate a position from")
            p, info["position_source"] = _gps_filled(tr.p["gps"], inputs.t_s), "gps"
    # the weighted covariance of the last position stage's cloud; none where no stage ran
    # (the position is then one sensor's track, which states no covariance)
    cov = (info["position_stage_outputs"][-1]["cov_m2"] if info["position_source"] == "cascade"
           else None)
    if spread is None:
        spread = np.zeros(inputs.n)
    R, _ = _run_stages(params.orientation_stages, tr.R, sensors, inputs, params, True, rng, info)
    info["orientation_source"] = "cascade"
    if R is None:
        src = next((s for s in ("imu", "vision") if s in tr.R), None)
        R = tr.R[src] if src else np.broadcast_to(np.asarray(inputs.init.R_level_imu), (
            inputs.n, 3, 3))
        info["orientation_source"] = src or "initial attitude (constant)"
    info["seconds"] = time.perf_counter() - t0
    traj = Trajectory(inputs.t_s, make_T(R, p), world="level", body="imu")
    return FusionResult(traj, spread, n_gps_rejected=0, info=info, pos_cov_m2=cov)
