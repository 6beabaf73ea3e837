"""odofuse's default estimator: one joint error-state Kalman filter (ESKF).

A 17-state ESKF (position, velocity, attitude, two IMU biases, two mounting angles; the
state and its propagation live in :mod:`odofuse.fusion.eskf`) is driven by the IMU
(trapezoid over the samples bounding each frame interval; constant velocity without an
IMU or over gap-filled records), updated by VO relative poses (stochastic cloning of the
previous pose), by GPS positions behind a chi-square innovation gate with gate recovery,
by non-holonomic constraints, by zero-velocity updates and, with a speed sensor, by the
forward speed (with its scale factor as one more state), and smoothed by a
Rauch-Tung-Striebel pass (:func:`odofuse.fusion.smoother.rts_smoother`; the forward,
causal track stays in ``info["T_level_imu_filtered"]``).

Modules: :mod:`.settings` (``JointParams`` and its parts, ``fusion.joint.*``),
:mod:`.prior` (the noise figures and initial stds handed to the state), :mod:`.filter`
(the step-able filter), :mod:`.run` (the batch run). ``docs/joint_filter.md`` gives the
design reasons, ``docs/decisions/`` the measured choices behind the defaults.
"""

from odofuse.fusion.joint.filter import JointEpoch, JointFilter, anchored_pose, make_filter
from odofuse.fusion.joint.prior import eskf_params
from odofuse.fusion.joint.run import filter_for, initial_alignment, run_joint
from odofuse.fusion.joint.settings import (
    BiasFault,
    GpsUpdate,
    ImuNoise,
    InitialPrior,
    JointParams,
    MotionNoise,
    Nhc,
    Smoother,
    SpeedUpdate,
    VoUpdate,
    Zupt,
)

__all__ = ["JointParams", "ImuNoise", "GpsUpdate", "VoUpdate", "SpeedUpdate", "MotionNoise",
           "InitialPrior", "Nhc", "Zupt", "BiasFault", "Smoother", "JointFilter", "JointEpoch",
           "make_filter", "anchored_pose", "eskf_params", "filter_for", "initial_alignment",
           "run_joint"]
