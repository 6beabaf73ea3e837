"""Sensor fault injection (pure, seeded): the thesis's robustness claims made measurable.

Faults are configuration (group ``faults``), combinable, and recorded in the run. Each
sensor has its own block so a GPS fault never invalidates cached vision steps.
Times are seconds from the first frame; windows are ``[start, end)``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from odofuse.core.checks import all_of, at_least, between, check, finite, one_of, optional
from odofuse.core.types import GpsFixes, ImuSamples, Trajectory
from odofuse.errors import ConfigError

__all__ = [
    "BIAS_STEP_WINDOW_S",
    "GpsFaults",
    "VisionFaults",
    "ImuFaults",
    "FaultParams",
    "in_windows",
    "apply_gps_faults",
    "apply_imu_faults",
    "vision_fault_frames",
    "window_errors",
    "fault_record",
    "FRAME_CODES",
]

Windows = tuple[tuple[float, float], ...]

#: Length (s) of the report window that follows an IMU bias step.
BIAS_STEP_WINDOW_S = 10.0


def _check_windows(windows: Windows, key: str) -> Windows:
    out = tuple((float(a), float(b)) for a, b in windows)
    for a, b in out:
        if not (np.isfinite(a) and np.isfinite(b)) or b <= a:
            raise ConfigError(f"{key}: window ({a}, {b}) must have start < end")
    return out


@dataclass(frozen=True)
class GpsFaults:
    """GPS faults.

    outages_s : windows with no fixes at all (a tunnel).
    jump_fraction : fraction of the remaining fixes replaced by multipath jumps (exactly
        ``round(jump_fraction * M)`` of the ``M`` fixes left after outages, at random).
    jump_m : horizontal size of a jump (m), random direction.
    """

    outages_s: Windows = ()
    jump_fraction: float = 0.0
    jump_m: float = 30.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "outages_s",
                           _check_windows(self.outages_s, "faults.gps.outages_s"))
        check(self, "faults.gps", jump_fraction=between(0.0, 1.0),
              jump_m=all_of(finite(), at_least(0.0)))

    @property
    def active(self) -> bool:
        return bool(self.outages_s) or self.jump_fraction > 0


@dataclass(frozen=True)
class VisionFaults:
    """Vision blackouts: frames in ``blackout_s`` are ``mode``: dropped, black or saturated.

    on_bad_frame : what an unreadable image file does mid-sequence: ``"error"`` (default:
        the run stops with a :class:`~odofuse.errors.DataFormatError` naming the file and
        the frame) or ``"skip"`` (the frame is treated as dropped and counted in the report
        as ``vo_skipped_frames``).
    """

    blackout_s: Windows = ()
    mode: str = "black"
    on_bad_frame: str = "error"

    def __post_init__(self) -> None:
        object.__setattr__(self, "blackout_s",
                           _check_windows(self.blackout_s, "faults.vision.blackout_s"))
        check(self, "faults.vision", mode=one_of("drop", "black", "saturated"),
              on_bad_frame=one_of("error", "skip"))

    @property
    def active(self) -> bool:
        return bool(self.blackout_s)


@dataclass(frozen=True)
class ImuFaults:
    """IMU faults: a bias step from ``bias_step_t_s`` on, noise bursts, timestamp jitter."""

    bias_step_t_s: float | None = None
    bias_step_accel_mps2: tuple[float, float, float] = (0.0, 0.0, 0.0)
    bias_step_gyro_radps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    noise_burst_s: Windows = ()
    noise_burst_accel_mps2: float = 0.5
    noise_burst_gyro_radps: float = 0.02
    timestamp_jitter_s: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "noise_burst_s",
                           _check_windows(self.noise_burst_s, "faults.imu.noise_burst_s"))
        check(self, "faults.imu", timestamp_jitter_s=all_of(finite(), at_least(0.0)),
              bias_step_t_s=optional(finite()))

    @property
    def active(self) -> bool:
        return (self.bias_step_t_s is not None or bool(self.noise_burst_s)
                or self.timestamp_jitter_s > 0)


@dataclass(frozen=True)
class FaultParams:
    """All faults of a run (config group ``faults``); ``name`` labels it in reports."""

    name: str = "none"
    gps: GpsFaults = field(default_factory=GpsFaults)
    vision: VisionFaults = field(default_factory=VisionFaults)
    imu: ImuFaults = field(default_factory=ImuFaults)

    def windows(self) -> dict[str, Windows]:
        """Fault windows by sensor, for the per-window error report.

        A bias step has no end: its window ``imu_bias`` is the first ``BIAS_STEP_WINDOW_S``
        seconds after the step (the report's "after" window is the 10 s following those).
        """
        out = {"gps": self.gps.outages_s, "vision": self.vision.blackout_s,
               "imu": self.imu.noise_burst_s}
        if self.imu.bias_step_t_s is not None:
            t = float(self.imu.bias_step_t_s)
            out["imu_bias"] = ((t, t + BIAS_STEP_WINDOW_S),)
        return out

    @property
    def active(self) -> bool:
        """True when any fault is injected."""
        return self.gps.active or self.vision.active or self.imu.active

    def record(self) -> dict[str, Any]:
        """The faults as plain JSON-able data, for ``metrics.json`` (``info.faults``)."""
        doc = dataclasses.asdict(self)
        for block in ("gps", "vision", "imu"):
            doc[block] = {k: [list(w) for w in v] if k.endswith("_s") and isinstance(v, tuple)
                          else list(v) if isinstance(v, tuple) else v
                          for k, v in doc[block].items()}
        doc["active"] = self.active
        return doc


def in_windows(t_s: np.ndarray, windows: Windows) -> np.ndarray:
    """(N,) bool: ``t_s`` inside any ``[start, end)`` window."""
    t = np.asarray(t_s, dtype=float)
    mask = np.zeros(t.shape, dtype=bool)
    for a, b in windows:
        mask |= (t >= a) & (t < b)
    return mask


def apply_gps_faults(fixes: GpsFixes, faults: GpsFaults, t0_s: float,
                     rng: np.random.Generator) -> tuple[GpsFixes, np.ndarray]:
    """Remove outage fixes and replace a fraction by jumps.

    Returns
    -------
    ``(faulty fixes, jumped (M,) bool)`` where ``jumped`` flags the fixes moved by a jump.
    ``lla`` is kept for the jumped fixes (only the ENU position, which the filters use, moves).
    """
    kept = fixes.slice(~in_windows(fixes.t_s - t0_s, faults.outages_s))
    t, lla, enu = kept.t_s, kept.lla_deg_deg_m, kept.p_enu_m.copy()
    # exactly round(fraction * M) fixes, chosen at random (not a Bernoulli draw per fix, whose
    # realised rate scatters: 5 of 300 fixes for 5 % with some seeds)
    jumped = np.zeros(len(t), dtype=bool)
    n_jumps = int(round(faults.jump_fraction * len(t)))
    jumped[rng.choice(len(t), size=n_jumps, replace=False)] = True
    angle = rng.uniform(-np.pi, np.pi, size=len(t))
    enu[jumped, 0] += faults.jump_m * np.cos(angle[jumped])
    enu[jumped, 1] += faults.jump_m * np.sin(angle[jumped])
    return GpsFixes(t, lla, enu, kept.cov_enu_m2), jumped


def apply_imu_faults(imu: ImuSamples, faults: ImuFaults, rng: np.random.Generator) -> ImuSamples:
    """A bias step, noise bursts and timestamp jitter applied to IMU samples."""
    t_rel = imu.t_s - imu.t_s[0]
    accel = imu.accel_mps2.copy()
    gyro = imu.gyro_radps.copy()
    if faults.bias_step_t_s is not None:
        after = t_rel >= faults.bias_step_t_s
        accel[after] += np.asarray(faults.bias_step_accel_mps2)
        gyro[after] += np.asarray(faults.bias_step_gyro_radps)
    burst = in_windows(t_rel, faults.noise_burst_s)
    accel[burst] += rng.normal(0.0, faults.noise_burst_accel_mps2, size=(burst.sum(), 3))
    gyro[burst] += rng.normal(0.0, faults.noise_burst_gyro_radps, size=(burst.sum(), 3))
    t = imu.t_s
    if faults.timestamp_jitter_s > 0:
        dt_min = float(np.min(np.diff(t))) if len(t) > 1 else 1.0
        jitter = np.clip(rng.normal(0.0, faults.timestamp_jitter_s, size=len(t)),
                         -0.45 * dt_min, 0.45 * dt_min)
        t = t + jitter
    return ImuSamples(t, accel, gyro, imu.records_per_sample)


def vision_fault_frames(t_s: np.ndarray, faults: VisionFaults) -> np.ndarray:
    """(N,) bool: frames hit by a vision blackout (``t_s`` from the first frame)."""
    return in_windows(np.asarray(t_s) - t_s[0], faults.blackout_s)


def window_errors(est: Trajectory, ref: Trajectory, faults: FaultParams,
                   t0_s: float | None = None) -> dict[str, float]:
    """Position error during each fault window and for 10 s after it.

    Windows are seconds from ``t0_s`` (the first frame of the drive; default the first
    reference time). Per window ``k`` of a sensor: ``fault_<sensor><k>_during_rmse_m``,
    ``..._during_max_m``, ``..._after10s_rmse_m``, ``..._after10s_max_m``, the distance
    driven inside the window ``..._distance_m`` and ``..._during_max_pct`` (the largest
    error inside it in % of that distance). NaN when no pose falls inside.
    """
    out: dict[str, float] = {}
    err = np.linalg.norm(est.p_world_m - ref.p_world_m, axis=1)
    t = est.t_s - (ref.t_s[0] if t0_s is None else t0_s)
    nan = float("nan")
    for sensor, windows in faults.windows().items():
        for k, (a, b) in enumerate(windows):
            name = f"fault_{sensor}{k}"
            for label, (lo, hi) in (("during", (a, b)), ("after10s", (b, b + 10.0))):
                e = err[in_windows(t, ((lo, hi),))]
                out[f"{name}_{label}_rmse_m"] = float(np.sqrt(np.mean(e ** 2))) if e.size else nan
                out[f"{name}_{label}_max_m"] = float(e.max()) if e.size else nan
            sel = in_windows(t, ((a, b),))
            dist = nan
            if sel.sum() > 1:
                dist = float(np.linalg.norm(np.diff(ref.p_world_m[sel], axis=0), axis=1).sum())
            out[f"{name}_distance_m"] = dist
            out[f"{name}_during_max_pct"] = (100.0 * out[f"{name}_during_max_m"] / dist
                                             if dist > 0 else nan)
    return out


FRAME_CODES = {"ok": 0, "fault": 1, "skipped": 2}
"""Per-frame codes of the VO track: frame read as is, inside a blackout, skipped unreadable."""


def fault_record(faults: FaultParams, n_fixes_in: int, fixes: GpsFixes | None,
                 jumped: np.ndarray | None, frame_codes: np.ndarray | None) -> dict[str, Any]:
    """What was injected (``metrics.json`` ``info.faults``) and what it hit.

    Parameters
    ----------
    n_fixes_in : fixes the dataset had. fixes, jumped : the GPS step's fixes and (M,) jump
        flags (None without GPS). frame_codes : (N,) :data:`FRAME_CODES` of the VO frames.
    """
    doc = faults.record()
    if fixes is not None:
        doc["gps_fixes"] = int(len(fixes))
        doc["gps_fixes_removed"] = int(n_fixes_in - len(fixes)) if n_fixes_in else 0
        doc["gps_jumps"] = int(np.sum(jumped)) if jumped is not None else 0
    if frame_codes is not None:
        codes = np.asarray(frame_codes)
        doc["vision_fault_frames"] = int(np.sum(codes == FRAME_CODES["fault"]))
        doc["vision_skipped_frames"] = [int(i) for i in
                                        np.flatnonzero(codes == FRAME_CODES["skipped"])]
    return doc
