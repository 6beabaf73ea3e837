"""IMU strapdown dead reckoning (thesis ch. 4), with rest-bias calibration and a stated start.

Pure numpy/scipy: no files, no OpenCV, no Hydra.

Frames and conventions
----------------------
* Body ``"imu"``: KITTI OXTS axes, x forward, y left, z up. The accelerometer measures the
  specific force ``f = R_level_imu^T (a_level + g e_up) + b_a``: +9.81 m/s^2 on z at rest.
* Navigation frame ``"level"``: ENU axes, origin at the dataset's first fix.
* Attitude ``R_level_imu``; Euler angles through ``odofuse.core.geometry.rpy_from_rot``
  (KITTI order ``Rz(yaw) Ry(pitch) Rx(roll)``).
* Mounting (``ImuParams.mounting``, :func:`imu_mounting`): an IMU turned in the car has its
  samples turned into the car frame first (:mod:`odofuse.core.mounting`), so that ``"imu"``
  above is the car's frame (x along the direction of travel) for everything after.

Modules
-------
* :mod:`~odofuse.core.imu.params`: :class:`ImuParams` (config group ``imu``).
* :mod:`odofuse.core.strapdown`: the integration (``imu.integration``).
* :mod:`~odofuse.core.imu.rest`: rest detection, rest biases, levelling (``imu.bias``).
* :mod:`~odofuse.core.imu.gps_motion`: GPS speed, fix noise and course heading.
* :mod:`~odofuse.core.imu.alignment`: the initial state (``imu.init_source``), in-motion
  alignment.
* :mod:`~odofuse.core.imu.state`: :class:`InitialState` and the dead reckoning from it.
* :mod:`~odofuse.core.imu.dead_reckoning`: the IMU step (:func:`run_dead_reckoning`) and the
  mounting (:func:`imu_mounting`).
"""

from odofuse.core.imu.alignment import align_in_motion, initial_fixes, initial_state
from odofuse.core.imu.dead_reckoning import (
    DeadReckoning,
    causal_start_fixes,
    hold_filled_samples,
    imu_mounting,
    run_dead_reckoning,
)
from odofuse.core.imu.gps_motion import (
    gps_course_start_s,
    gps_heading,
    gps_noise_m,
    gps_speed_over,
)
from odofuse.core.imu.params import ImuParams
from odofuse.core.imu.rest import (
    detect_rest_interval,
    estimate_bias,
    level_attitude,
    rest_interval_from_seconds,
)
from odofuse.core.imu.state import ImuBias, InitialState, dead_reckon
from odofuse.core.strapdown import integrate_imu

__all__ = [
    "ImuParams",
    "initial_fixes",
    "InitialState",
    "ImuBias",
    "DeadReckoning",
    "hold_filled_samples",
    "detect_rest_interval",
    "rest_interval_from_seconds",
    "gps_speed_over",
    "level_attitude",
    "gps_noise_m",
    "gps_course_start_s",
    "gps_heading",
    "align_in_motion",
    "estimate_bias",
    "initial_state",
    "integrate_imu",
    "dead_reckon",
    "run_dead_reckoning",
    "causal_start_fixes",
    "imu_mounting",
]
