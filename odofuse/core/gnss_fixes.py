"""Real GNSS fixes: the per-fix covariance a receiver states, and the level frame.

Pure numpy: no files, no OpenCV, no Hydra. A real receiver's fixes
(``sensor_msgs/NavSatFix``, an NMEA log) are used as recorded (:func:`odofuse.core.gnss.
recorded_gps`); where a fix states its ENU covariance (``GpsFixes.cov_enu_m2``) the joint
filter takes it as that fix's measurement noise (:func:`known_covariance` says which do).
"""

from __future__ import annotations

import numpy as np

from odofuse.core.geodesy import lla_to_level_m
from odofuse.core.types import GpsFixes

__all__ = ["fixes_in_level_frame", "known_covariance", "covariance_sigma_enu_m"]


def fixes_in_level_frame(t_s: np.ndarray, lla_deg_deg_m: np.ndarray,
                         origin_lla_deg_deg_m: np.ndarray) -> GpsFixes:
    """Geodetic fixes in a dataset's level frame about ``origin`` (its first fix):
    :func:`odofuse.core.geodesy.lla_to_level_m`, the frame the KITTI loaders use.

    Parameters
    ----------
    t_s : (N,) seconds on the dataset's clock. lla_deg_deg_m : (N, 3) latitude, longitude
        (deg), height (m). origin_lla_deg_deg_m : (3,) the level frame's origin.
    """
    lla = np.asarray(lla_deg_deg_m, float).reshape(-1, 3)
    return GpsFixes(t_s, lla, lla_to_level_m(lla, origin_lla_deg_deg_m))


def known_covariance(cov_enu_m2: np.ndarray | None) -> np.ndarray:
    """(N,) bool: fixes whose stated (3, 3) ENU covariance is usable, i.e. symmetric
    positive definite. A receiver that does not know it states zeros (``NavSatFix``
    ``COVARIANCE_TYPE_UNKNOWN``): such a fix has no stated covariance. None: no fix has."""
    if cov_enu_m2 is None:
        return np.zeros(0, bool)
    C = np.asarray(cov_enu_m2, float)
    if len(C) == 0:
        return np.zeros(0, bool)
    sym = np.all(np.abs(C - np.swapaxes(C, -1, -2)) <= 1e-9 * (1.0 + np.abs(C)), axis=(1, 2))
    with np.errstate(invalid="ignore"):
        pd = np.linalg.eigvalsh(0.5 * (C + np.swapaxes(C, -1, -2)))[:, 0] > 0
    return sym & pd


def covariance_sigma_enu_m(cov_enu_m2: np.ndarray | None) -> np.ndarray | None:
    """(3,) typical per-axis std (m) of the fixes' stated covariances: the square root of
    the median variance of each axis over the fixes with a usable one
    (:func:`known_covariance`); None when none has."""
    ok = known_covariance(cov_enu_m2)
    if cov_enu_m2 is None or not ok.any():
        return None
    var = np.diagonal(np.asarray(cov_enu_m2, float)[ok], axis1=1, axis2=2)
    return np.sqrt(np.median(var, axis=0))
