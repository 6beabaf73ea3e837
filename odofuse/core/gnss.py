"""GPS sensor model (thesis ch. 5): service accuracies, accuracy-measure conversion, noise.

Pure numpy: no files, no OpenCV, no Hydra.

* :data:`SERVICE_ACCURACY_M` is thesis Table 2 (metres).
* :data:`CONVERSION` is thesis Table 3: ``CONVERSION[given][wanted]`` is the factor that turns
  an accuracy figure quoted in the measure ``given`` into the measure ``wanted``
  (``RMS = 0.409 x R95``). "RMS" is read as the one-dimensional RMS, i.e. the per-axis
  standard deviation of a zero-mean error (the horizontal measures CEP, DRMS, R95, 2DRMS
  and R99.7 are then the usual circular-normal multiples of it: CEP = 1.18 sigma,
  DRMS = sqrt(2) sigma, ...).
* :func:`simulate_gps` degrades an RTK-grade truth (KITTI's OXTS) to a chosen service class
  with a seeded generator, and cuts fixes out over outage windows (tunnels). The error of
  each fix (:func:`gps_errors`, ``GpsParams.error_model``) is ``"white"`` (independent per
  fix, the thesis's model) or ``"gauss_markov"``: first-order Gauss-Markov per axis with the
  same std and a correlation time (real receivers' errors are correlated over tens of
  seconds), optionally plus multipath jumps (horizontal offsets of a few metres that
  start at random, a Poisson process, and last some seconds).
* :func:`gps_trajectory` is the "GPS alone" sensor: positions from the fixes, yaw from the
  course over ground, roll = pitch = 0.
* Real fixes (a bag's ``NavSatFix``, an NMEA log) are used as recorded
  (``GpsParams.simulate`` False, :func:`recorded_gps`: only the outage windows apply);
  :func:`resolve_simulate` gives the default per dataset. :mod:`odofuse.core.gnss_fixes`
  reads what such fixes state (their per-fix covariance) and puts geodetic fixes in a
  dataset's level frame.

Frames: ``p_enu_m`` is east, north, up about the dataset's first fix, which is the
navigation frame ``"level"`` of every odofuse track; the GPS body is the IMU (``"imu"``),
i.e. the antenna lever arm is neglected (KITTI's OXTS solution is given at the IMU).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from odofuse.core.geometry import make_T, rot_z
from odofuse.core.noise import gauss_markov
from odofuse.core.types import GpsFixes, Trajectory
from odofuse.errors import ConfigError

__all__ = [
    "SERVICE_ACCURACY_M",
    "ACCURACY_UNITS",
    "CONVERSION",
    "convert_accuracy",
    "sigma_per_axis_m",
    "enu_to_local",
    "local_to_enu",
    "GpsParams",
    "GPS_ERROR_MODELS",
    "TRUTH_GRADE_DATASETS",
    "resolve_simulate",
    "recorded_gps",
    "outage_mask",
    "drop_fixes_at",
    "gps_errors",
    "simulate_gps",
    "course_over_ground",
    "gps_trajectory",
]

#: Thesis Table 2: accuracy of each GPS service (m), quoted in the unit ``GpsParams.accuracy_unit``.
SERVICE_ACCURACY_M: Mapping[str, float] = MappingProxyType(
    {"SPS": 1.5, "SBAS": 0.6, "DGPS": 0.4, "PPP": 0.1, "RTK": 0.01}
)

#: Accuracy measures of thesis Table 3, in its row/column order.
ACCURACY_UNITS: tuple[str, ...] = ("RMS", "CEP", "DRMS", "R95", "2DRMS", "R99.7")

_TABLE3 = np.array(
    [
        [1.0, 1.18, 1.41, 2.45, 2.83, 3.41],
        [0.849, 1.0, 1.2, 2.08, 2.4, 2.9],
        [0.707, 0.833, 1.0, 1.73, 2.0, 2.41],
        [0.409, 0.481, 0.578, 1.0, 1.16, 1.39],
        [0.354, 0.416, 0.5, 0.865, 1.0, 1.21],
        [0.293, 0.345, 0.415, 0.718, 0.830, 1.0],
    ]
)
_TABLE3.setflags(write=False)

#: Thesis Table 3 as a nested mapping: ``CONVERSION[given][wanted]`` (rows given, columns wanted).
CONVERSION: Mapping[str, Mapping[str, float]] = MappingProxyType(
    {
        row: MappingProxyType({col: float(_TABLE3[i, j]) for j, col in enumerate(ACCURACY_UNITS)})
        for i, row in enumerate(ACCURACY_UNITS)
    }
)

#: Values of ``gps.error_model``.
GPS_ERROR_MODELS: tuple[str, ...] = ("white", "gauss_markov")

#: Dataset kinds (``Sequence.name`` up to its first ``/``) whose fixes are the truth:
#: KITTI's OXTS (RTK-grade, the reference of the benchmark) and odofuse's synthetic drives.
#: ``gps.simulate=null`` adds the error model to these and to no other.
TRUTH_GRADE_DATASETS: tuple[str, ...] = ("kitti_raw", "kitti_odometry", "synthetic")

_NMEA_BAD_POLICIES = ("error", "skip")  # odofuse.io.nmea.NMEA_BAD_POLICIES

# WGS-84, for the first-order lla update of simulated fixes.
_WGS84_A_M = 6378137.0
_WGS84_E2 = 6.69437999014e-3


def _unit(name: str, key: str) -> str:
    """Canonical (upper-case) accuracy measure, or ConfigError naming ``key``."""
    canon = str(name).strip().upper()
    if canon not in ACCURACY_UNITS:
        raise ConfigError(
            f"{key}: unknown accuracy unit {name!r}; allowed: {', '.join(ACCURACY_UNITS)}"
        )
    return canon


def convert_accuracy(
    value_m: float, from_unit: str, to_unit: str, key: str = "gps.accuracy_unit"
) -> float:
    """Convert an accuracy figure between measures with thesis Table 3.

    Parameters
    ----------
    value_m : accuracy (m) quoted in ``from_unit``.
    from_unit, to_unit : one of :data:`ACCURACY_UNITS` (case-insensitive).
    key : configuration key named in the error message.

    Returns
    -------
    The same accuracy expressed in ``to_unit`` (m), e.g. ``convert_accuracy(1.5, "CEP",
    "RMS") = 1.2735``.

    Raises
    ------
    ConfigError : unknown unit (the message names ``key`` and the allowed values).
    """
    src, dst = _unit(from_unit, key), _unit(to_unit, key)
    return float(value_m) * CONVERSION[src][dst]


def sigma_per_axis_m(service: str, accuracy_unit: str, sigma_m: float | None = None) -> float:
    """Per-axis standard deviation (m) of a GPS service class.

    Parameters
    ----------
    service : key of :data:`SERVICE_ACCURACY_M` (case-insensitive), config key ``gps.service``.
    accuracy_unit : the measure in which the service figure is quoted (config key
        ``gps.accuracy_unit``); it is converted to RMS, the per-axis sigma.
    sigma_m : explicit per-axis sigma (m); overrides the service figure when given (the
        service and unit are still validated).

    Raises
    ------
    ConfigError : unknown service or unit, or a non-positive ``sigma_m``.
    """
    svc = str(service).strip().upper()
    if svc not in SERVICE_ACCURACY_M:
        raise ConfigError(
            f"gps.service: unknown GPS service {service!r}; allowed: "
            f"{', '.join(SERVICE_ACCURACY_M)}"
        )
    unit = _unit(accuracy_unit, "gps.accuracy_unit")
    if sigma_m is not None:
        if not np.isfinite(sigma_m) or sigma_m < 0:
            raise ConfigError(f"gps.sigma_m: must be a finite value >= 0, got {sigma_m!r}")
        return float(sigma_m)
    return convert_accuracy(SERVICE_ACCURACY_M[svc], unit, "RMS")


def _rotation_about_up(azimuth_rad: float) -> np.ndarray:
    c, s = np.cos(azimuth_rad), np.sin(azimuth_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def enu_to_local(p_enu_m: np.ndarray, azimuth_rad: float) -> np.ndarray:
    """Thesis ch. 5 rotation of ENU coordinates into the local frame of azimuth ``theta``.

    ``L = E cos(theta) - N sin(theta)``, ``M = E sin(theta) + N cos(theta)``, Up unchanged.

    Parameters
    ----------
    p_enu_m : (N, 3) or (3,) east, north, up (m).
    azimuth_rad : azimuth angle theta of the local frame (rad).

    Returns
    -------
    Same shape: local L, M, Up (m).
    """
    p = np.asarray(p_enu_m, dtype=float)
    return p @ _rotation_about_up(azimuth_rad).T


def local_to_enu(p_local_m: np.ndarray, azimuth_rad: float) -> np.ndarray:
    """Inverse of :func:`enu_to_local`: (N, 3) or (3,) L, M, Up (m) -> east, north, up (m)."""
    p = np.asarray(p_local_m, dtype=float)
    return p @ _rotation_about_up(azimuth_rad)


@dataclass(frozen=True)
class GpsParams:
    """GPS sensor model parameters (config group ``gps``).

    Attributes
    ----------
    service : GPS service class, key of :data:`SERVICE_ACCURACY_M`.
    accuracy_unit : the measure (Table 3) in which the service figure is quoted.
    sigma_m : explicit horizontal per-axis sigma (m), overriding the service figure.
    vertical_factor : vertical sigma = ``vertical_factor`` x horizontal sigma.
    outages_s : ``(start, end)`` windows in seconds from the first fix; fixes with
        ``start <= t - t0 < end`` are removed.
    error_model : ``"white"`` (independent per fix) or ``"gauss_markov"`` (first-order
        Gauss-Markov per axis, std :attr:`sigma_enu_m`, correlation time
        ``correlation_time_s``).
    correlation_time_s : correlation time of the ``gauss_markov`` errors (s).
    multipath_rate_hz : mean rate of multipath jumps (per second; 0: none), either model.
    multipath_m : horizontal size of a jump (m; each jump draws ``U(0.5, 1.5) x`` it, in a
        random direction). multipath_duration_s : how long a jump's offset lasts (s).
    simulate : add the error model above to the fixes (True: the fixes are a truth to
        degrade, KITTI's OXTS), or use them as recorded (False: a real receiver's fixes);
        None: by the dataset (:func:`resolve_simulate`). With False, ``sigma_m`` is the
        filter's figure for fixes that state no covariance, and the service class is unused.
    nmea_path : an NMEA 0183 log (GGA, RMC for the date) whose fixes replace the dataset's
        (``odofuse.io.nmea``); None: the dataset's own.
    nmea_t0_unix_s : the UTC time (s since the Unix epoch) of the dataset's ``t_s = 0``;
        None: the dataset's own (``Sequence.t0_unix_s``).
    nmea_on_bad_sentence : ``"error"`` (a malformed line stops the run, naming the file and
        line) or ``"skip"`` (it is left out and counted).
    """

    service: str = "SPS"
    accuracy_unit: str = "RMS"
    sigma_m: float | None = None
    vertical_factor: float = 1.5
    outages_s: tuple[tuple[float, float], ...] = ()
    error_model: str = "white"
    correlation_time_s: float = 30.0
    multipath_rate_hz: float = 0.0
    multipath_m: float = 3.0
    multipath_duration_s: float = 5.0
    simulate: bool | None = None
    nmea_path: str | None = None
    nmea_t0_unix_s: float | None = None
    nmea_on_bad_sentence: str = "error"

    def __post_init__(self) -> None:
        sigma_per_axis_m(self.service, self.accuracy_unit, self.sigma_m)  # validates
        if self.error_model not in GPS_ERROR_MODELS:
            raise ConfigError(f"gps.error_model: unknown error model {self.error_model!r}; "
                              f"allowed: {', '.join(GPS_ERROR_MODELS)}")
        for key, value, low in (("correlation_time_s", self.correlation_time_s, 0.0),
                                ("multipath_duration_s", self.multipath_duration_s, 0.0)):
            if not (np.isfinite(value) and value > low):
                raise ConfigError(f"gps.{key}: must be finite and > 0, got {value!r}")
        for key, value in (("multipath_rate_hz", self.multipath_rate_hz),
                           ("multipath_m", self.multipath_m)):
            if not (np.isfinite(value) and value >= 0):
                raise ConfigError(f"gps.{key}: must be finite and >= 0, got {value!r}")
        if not np.isfinite(self.vertical_factor) or self.vertical_factor < 0:
            raise ConfigError(
                f"gps.vertical_factor: must be finite and >= 0, got {self.vertical_factor!r}"
            )
        windows = tuple((float(a), float(b)) for a, b in self.outages_s)
        for a, b in windows:
            if not (np.isfinite(a) and np.isfinite(b)) or b <= a:
                raise ConfigError(f"gps.outages_s: window ({a}, {b}) must have start < end")
        object.__setattr__(self, "outages_s", windows)
        if self.nmea_on_bad_sentence not in _NMEA_BAD_POLICIES:
            raise ConfigError(f"gps.nmea_on_bad_sentence: {self.nmea_on_bad_sentence!r} is not "
                              f"one of {', '.join(_NMEA_BAD_POLICIES)}")
        if self.nmea_t0_unix_s is not None and not np.isfinite(self.nmea_t0_unix_s):
            raise ConfigError(f"gps.nmea_t0_unix_s: must be finite, got {self.nmea_t0_unix_s!r}")
        if self.nmea_path is not None and not str(self.nmea_path).strip():
            raise ConfigError("gps.nmea_path: empty (null uses the dataset's own fixes)")

    @property
    def sigma_horizontal_m(self) -> float:
        """Per-axis sigma (m) of east and north."""
        return sigma_per_axis_m(self.service, self.accuracy_unit, self.sigma_m)

    @property
    def sigma_enu_m(self) -> np.ndarray:
        """(3,) per-axis sigma (m) of east, north, up."""
        s = self.sigma_horizontal_m
        return np.array([s, s, s * self.vertical_factor])


def resolve_simulate(simulate: bool | None, dataset_kind: str, from_nmea: bool = False) -> bool:
    """Whether the error model is added to the fixes (``gps.simulate``).

    An explicit ``simulate`` wins. None: True for the fixes of the datasets in
    :data:`TRUTH_GRADE_DATASETS` (``dataset_kind``, e.g. ``"kitti_raw"``), False for any
    other dataset (a bag) and for an NMEA log (``from_nmea``): a real receiver's fixes.
    """
    if simulate is not None:
        return bool(simulate)
    return not from_nmea and dataset_kind in TRUTH_GRADE_DATASETS


def recorded_gps(fixes: GpsFixes, params: GpsParams) -> GpsFixes:
    """Real fixes used as recorded (``gps.simulate=false``): no error added; the fixes
    inside ``params.outages_s`` are removed (a planned outage, like :func:`simulate_gps`'s)."""
    return fixes.slice(~outage_mask(fixes.t_s, params.outages_s))


def drop_fixes_at(fixes: GpsFixes, t_drop_s: np.ndarray) -> GpsFixes:
    """``fixes`` without those stamped at one of the times ``t_drop_s`` (s, exact match)."""
    return fixes.slice(~np.isin(np.asarray(fixes.t_s, float), np.asarray(t_drop_s, float)))


def outage_mask(t_s: np.ndarray, outages_s: tuple[tuple[float, float], ...]) -> np.ndarray:
    """(N,) bool, True where ``t_s - t_s[0]`` falls inside one of the ``(start, end)`` windows."""
    from odofuse.core.faults import in_windows

    t = np.asarray(t_s, dtype=float)
    return in_windows(t - t[0] if len(t) else t, outages_s)


def _enu_offset_to_dlla(lla_deg_deg_m: np.ndarray, d_enu_m: np.ndarray) -> np.ndarray:
    """First-order (N, 3) change of lat, lon (deg), alt (m) for small ENU offsets (N, 3) (m)."""
    lat = np.radians(lla_deg_deg_m[:, 0])
    h = lla_deg_deg_m[:, 2]
    w = np.sqrt(1.0 - _WGS84_E2 * np.sin(lat) ** 2)
    r_meridian = _WGS84_A_M * (1.0 - _WGS84_E2) / w**3 + h
    r_normal = (_WGS84_A_M / w + h) * np.cos(lat)
    return np.stack(
        [
            np.degrees(d_enu_m[:, 1] / r_meridian),
            np.degrees(d_enu_m[:, 0] / r_normal),
            d_enu_m[:, 2],
        ],
        axis=1,
    )


def _multipath(t: np.ndarray, params: GpsParams, rng: np.random.Generator) -> np.ndarray:
    """(N, 3) multipath offsets: jumps starting as a Poisson process of rate
    ``multipath_rate_hz``, each a horizontal offset of ``U(0.5, 1.5) multipath_m`` in a random
    direction held for ``multipath_duration_s`` (overlapping jumps add)."""
    out = np.zeros((len(t), 3))
    if params.multipath_rate_hz <= 0 or params.multipath_m <= 0 or len(t) == 0:
        return out
    span = float(t[-1] - t[0])
    n = rng.poisson(params.multipath_rate_hz * span)
    start = t[0] + rng.uniform(0.0, span, n)
    size = params.multipath_m * rng.uniform(0.5, 1.5, n)
    az = rng.uniform(-np.pi, np.pi, n)
    for t0, r, a in zip(start, size, az):
        on = (t >= t0) & (t < t0 + params.multipath_duration_s)
        out[on, 0] += r * np.cos(a)
        out[on, 1] += r * np.sin(a)
    return out


def gps_errors(t_s: np.ndarray, params: GpsParams, rng: np.random.Generator) -> np.ndarray:
    """(N, 3) ENU position errors (m) of fixes at the times ``t_s`` (s), per
    ``params.error_model``.

    ``"white"``: ``N(0, sigma_enu^2)`` independent per fix and axis (the draw of the thesis
    model: ``rng.standard_normal((N, 3)) * sigma_enu``). ``"gauss_markov"``:
    :func:`odofuse.core.noise.gauss_markov` per axis with std ``sigma_enu`` and
    ``correlation_time_s``, so ``E[e_j e_k] = sigma^2 exp(-|t_j - t_k| / tau)``. Multipath
    jumps (:attr:`GpsParams.multipath_rate_hz`) are added to either, drawn from a child
    stream of ``rng`` (the white draw is unchanged by them).
    """
    t = np.asarray(t_s, dtype=float)
    r_mp = rng.spawn(1)[0]
    if params.error_model == "white":
        err = rng.standard_normal((len(t), 3)) * params.sigma_enu_m
    else:
        err = gauss_markov(t, params.sigma_enu_m, params.correlation_time_s, rng, dims=3)
    return err + _multipath(t, params, r_mp)


def simulate_gps(truth: GpsFixes, params: GpsParams, rng: np.random.Generator) -> GpsFixes:
    """Degrade true fixes to the service class of ``params``.

    The errors of :func:`gps_errors` (by default white Gaussian noise, independent per axis
    and per fix, with sigmas :attr:`GpsParams.sigma_enu_m`) are added to the ENU positions;
    fixes inside the outage windows are then removed (the noise is drawn for every fix
    first, so an outage does not change the noise of the fixes it keeps). The geodetic
    ``lla`` is moved by the same offset to first order (meridian and normal radii of WGS-84
    at each fix): for offsets of metres its error is below a micrometre, so ``lla`` and
    ``p_enu_m`` stay consistent without needing the geodesy module.

    Parameters
    ----------
    truth : RTK-grade fixes (KITTI OXTS).
    params : service, unit, sigma, vertical factor, outages.
    rng : seeded generator (the only source of randomness).

    Returns
    -------
    New :class:`GpsFixes`; possibly fewer fixes than ``truth``.
    """
    noise = gps_errors(truth.t_s, params, rng)
    keep = ~outage_mask(truth.t_s, params.outages_s)
    lla = truth.lla_deg_deg_m + _enu_offset_to_dlla(truth.lla_deg_deg_m, noise)
    return GpsFixes(truth.t_s, lla, truth.p_enu_m + noise).slice(keep)


def _local_slopes(t_s: np.ndarray, y: np.ndarray, half_window_s: float) -> np.ndarray:
    """Least-squares slope of ``y`` (N, D) against time inside ``|t - t_k| <= half_window_s``.

    Vectorised with prefix sums; a window with fewer than two samples gives NaN.
    """
    t = t_s - t_s[0]
    tol = 1e-9 * max(1.0, float(t[-1]))  # so that float rounding keeps windows symmetric
    lo = np.searchsorted(t, t - half_window_s - tol, side="left")
    hi = np.searchsorted(t, t + half_window_s + tol, side="right")

    def window_sum(a: np.ndarray) -> np.ndarray:
        c = np.concatenate([np.zeros((1,) + a.shape[1:]), np.cumsum(a, axis=0)])
        return c[hi] - c[lo]

    n = (hi - lo).astype(float)[:, None]
    s_t, s_tt = window_sum(t)[:, None], window_sum(t * t)[:, None]
    s_y, s_ty = window_sum(y), window_sum(t[:, None] * y)
    den = n * s_tt - s_t**2
    with np.errstate(invalid="ignore", divide="ignore"):
        slope = (n * s_ty - s_t * s_y) / den
    slope[(n[:, 0] < 2) | (den[:, 0] <= 1e-12)] = np.nan
    return slope


def course_over_ground(
    t_s: np.ndarray,
    p_enu_m: np.ndarray,
    window_s: float = 2.0,
    min_speed_mps: float = 2.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Course (yaw of the velocity) and horizontal velocity from positions.

    The velocity at each fix is the least-squares slope of the positions over the fixes within
    ``window_s / 2`` of it (the noise-optimal finite difference; for SPS noise of 1.5 m and a
    2 s window at 10 Hz its per-axis sigma is about 0.5 m/s). Where the speed is below
    ``min_speed_mps`` the course is held from the previous fix (the first valid course is
    held backwards); when no fix moves fast enough the course is 0 (east).

    Parameters
    ----------
    t_s : (N,) seconds. p_enu_m : (N, 3) east, north, up (m).
    window_s : width of the fitting window (s). min_speed_mps : speed below which yaw is held.

    Returns
    -------
    yaw_rad : (N,) course, 0 = east, counter-clockwise positive (the OXTS convention).
    v_enu_mps : (N, 3) fitted velocity (NaN where fewer than two fixes are in the window).
    """
    t = np.asarray(t_s, dtype=float)
    p = np.asarray(p_enu_m, dtype=float)
    if len(t) < 2:
        return np.zeros(len(t)), np.full((len(t), 3), np.nan)
    v = _local_slopes(t, p, window_s / 2.0)
    speed = np.hypot(v[:, 0], v[:, 1])
    valid = np.isfinite(speed) & (speed >= min_speed_mps)
    if not valid.any():
        return np.zeros(len(t)), v
    yaw = np.where(valid, np.arctan2(v[:, 1], v[:, 0]), np.nan)
    last = np.maximum.accumulate(np.where(valid, np.arange(len(t)), -1))
    last[last < 0] = int(np.argmax(valid))
    return yaw[last], v


def gps_trajectory(
    fixes: GpsFixes, window_s: float = 2.0, min_speed_mps: float = 2.0
) -> Trajectory:
    """The "GPS alone" sensor model as a track ``T_level_imu``.

    Positions are the fixes' ENU coordinates; yaw is the course over ground
    (:func:`course_over_ground`: local least-squares velocity over ``window_s``, held while
    slower than ``min_speed_mps``); roll = pitch = 0 (a GPS does not observe them).

    Parameters
    ----------
    fixes : GPS fixes (ENU about the dataset's first fix), at least one.

    Returns
    -------
    ``Trajectory(fixes.t_s, T_level_imu, world="level", body="imu")``, one pose per fix
    (fewer poses than frames where outages removed fixes).
    """
    yaw, _ = course_over_ground(fixes.t_s, fixes.p_enu_m, window_s, min_speed_mps)
    T = make_T(rot_z(yaw), fixes.p_enu_m)
    return Trajectory(fixes.t_s, T, world="level", body="imu")
