"""GPS sensor model (thesis ch. 5): service accuracies, accuracy-measure conversion, noise.

Pure numpy: no files, no OpenCV, no Hydra.

* :mod:`~odofuse.core.gnss.accuracy`: :data:`SERVICE_ACCURACY_M` (thesis Table 2),
  :data:`CONVERSION` (thesis Table 3) and the per-axis sigma of a service class.
* :mod:`~odofuse.core.gnss.params`: :class:`GpsParams` (config group ``gps``) and
  :func:`resolve_simulate`, the default of ``gps.simulate`` per dataset.
* :mod:`~odofuse.core.gnss.simulate`: :func:`simulate_gps` degrades an RTK-grade truth
  (KITTI's OXTS) to a chosen service class with a seeded generator (:func:`gps_errors`:
  white, Gauss-Markov, multipath) and cuts fixes out over outage windows (tunnels); real
  fixes (a bag's ``NavSatFix``, an NMEA log) are used as recorded (:func:`recorded_gps`:
  only the outage windows apply).
* :mod:`~odofuse.core.gnss.track`: :func:`gps_trajectory` is the "GPS alone" sensor:
  positions from the fixes, yaw from the course over ground, roll = pitch = 0.
* :mod:`~odofuse.core.gnss.heading_floor`: :func:`rigid_fit_heading_sigma_rad`, the heading
  std that N fixes give a track of exact shape (the floor of any GPS-fused heading).

:mod:`odofuse.core.gnss_fixes` reads what real fixes state (their per-fix covariance) and
puts geodetic fixes in a dataset's level frame.

Frames: ``p_enu_m`` is east, north, up about the dataset's first fix, which is the
navigation frame ``"level"`` of every odofuse track; the GPS body is the IMU (``"imu"``),
i.e. the antenna lever arm is neglected (KITTI's OXTS solution is given at the IMU).
"""

from odofuse.core.gnss.accuracy import (
    ACCURACY_UNITS,
    CONVERSION,
    SERVICE_ACCURACY_M,
    convert_accuracy,
    enu_to_local,
    local_to_enu,
    sigma_per_axis_m,
)
from odofuse.core.gnss.params import (
    GPS_ERROR_MODELS,
    TRUTH_GRADE_DATASETS,
    GpsParams,
    resolve_simulate,
)
from odofuse.core.gnss.simulate import (
    drop_fixes_at,
    gps_errors,
    outage_mask,
    recorded_gps,
    simulate_gps,
)
from odofuse.core.gnss.track import course_over_ground, gps_trajectory, slope_noise_gain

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
    "slope_noise_gain",
    "gps_trajectory",
]
