"""Where each part of the joint filter's error state lies (:mod:`odofuse.fusion.eskf`).

Error state (17; 29 with VO; one more with the speed scale, last): ``[dp, dv, dtheta, dba,
dbg, dmount, dclone_p, dclone_theta, dvo_bore, dvo_scale, dvo_drift, ds]``. Pure numpy.
"""

from __future__ import annotations

from odofuse.core.geometry import skew

__all__ = ["N_BASE", "N_CLONE", "POS", "VEL", "ATT", "ACC_BIAS", "GYRO_BIAS", "CLONE_POS",
           "CLONE_ATT", "VO_BORE", "VO_SCALE", "VO_DRIFT", "MOUNT", "has_clone",
           "has_speed_scale", "skew"]

POS, VEL, ATT, ACC_BIAS, GYRO_BIAS = (slice(3 * i, 3 * i + 3) for i in range(5))
"""Slices of the position, velocity, attitude, accelerometer and gyro bias errors."""
MOUNT = slice(15, 17)
"""Slice of the mounting pitch, yaw of the vehicle frame in the IMU frame (rad)."""
CLONE_POS, CLONE_ATT = slice(17, 20), slice(20, 23)
"""Slices of the clone's position and attitude errors (with VO)."""
VO_BORE = slice(23, 25)
"""Slice of the pitch, yaw of VO's direction of travel in the IMU frame (rad; with VO)."""
VO_SCALE = slice(25, 26)
"""Slice of VO's distance scale-factor error (VO reads ``(1 + s)`` times the motion; with VO)."""
VO_DRIFT = slice(26, 29)
"""Slice of VO's rotation drift per metre travelled, in the current IMU frame (rad/m; with VO)."""
N_BASE, N_CLONE = 17, 29


def has_speed_scale(n: int) -> bool:
    """Whether an error state of size ``n`` ends with the speed scale factor (18 or 30)."""
    return n in (N_BASE + 1, N_CLONE + 1)


def has_clone(n: int) -> bool:
    """Whether an error state of size ``n`` holds the VO clone (and the boresight)."""
    return n >= N_CLONE

