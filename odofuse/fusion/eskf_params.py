"""Noise figures and constraint sigmas of the joint filter's state (:class:`EskfParams`)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["EskfParams"]


@dataclass(frozen=True)
class EskfParams:
    """Noise figures and constraint sigmas of :class:`EskfState`; the caller picks them for
    its sensor set (the joint filter's settings, ``fusion.joint.*``, document them). A
    density or random walk enters the process noise as ``sigma^2 dt``.

    Attributes
    ----------
    gravity_mps2 : magnitude of gravity (level frame, -z).
    accel_noise_density_mps2_per_sqrt_hz : accelerometer white-noise density
        (m/s^2/sqrt(Hz)), into the velocity.
    gyro_noise_density_radps_per_sqrt_hz : gyro white-noise density (rad/s/sqrt(Hz)), into
        the attitude (its level-frame roll and pitch, and its yaw where
        ``gyro_yaw_noise_density_radps_per_sqrt_hz`` is None).
    gyro_yaw_noise_density_radps_per_sqrt_hz : the gyro's noise density about the level
        frame's vertical, the yaw (rad/s/sqrt(Hz); None: ``gyro_noise_density``).
    accel_bias_rw_mps2_per_sqrt_s, gyro_bias_rw_radps_per_sqrt_s : bias random walks.
    pos_rw_m_per_sqrt_s : random walk of the position beside the IMU's motion (m/sqrt(s)).
    mount_rw_rad_per_sqrt_s : random walk of each mounting angle (an angle whose prior std
        is 0 stays fixed).
    gyro_end_weight, accel_end_weight : weight of the sample at the end of a propagation
        step (0.5 = trapezoid, 1.0 = end sample).
    cv_accel_noise_density_mps2_per_sqrt_hz, cv_gyro_noise_density_radps_per_sqrt_hz :
        noise densities of the IMU-free model (the position takes ``(sigma dt^2 / 2)^2``).
    nhc_lateral_sigma_mps, nhc_vertical_sigma_mps : std of the non-holonomic constraint on
        the vehicle-frame lateral and vertical velocity (None: no vertical constraint).
    zupt_sigma_mps : std of a zero-velocity update, per axis.
    speed_scale_sigma, speed_scale_rw_per_sqrt_s : prior std and random walk of the speed
        sensor's scale-factor error (dimensionless), used with ``use_speed``.
    vo_bore_sigma_rad, vo_bore_rw_rad_per_sqrt_s : prior std and random walk of each VO
        boresight angle (rad; with VO; 0 and 0 keep them at zero).
    vo_bore_pitch : estimate the boresight's pitch as well as its yaw (False: the pitch
        stays zero).
    vo_scale_sigma, vo_scale_rw_per_sqrt_s : prior std and random walk of VO's distance
        scale-factor error (dimensionless; with VO; 0 keeps it at zero).
    vo_drift_sigma_rad_per_m, vo_drift_rw_rad_per_m_per_sqrt_s : prior std and random walk
        of each axis of VO's rotation drift (rad per metre travelled; with VO; 0 keeps it
        at zero).
    """

    gravity_mps2: float
    accel_noise_density_mps2_per_sqrt_hz: float
    gyro_noise_density_radps_per_sqrt_hz: float
    accel_bias_rw_mps2_per_sqrt_s: float
    gyro_bias_rw_radps_per_sqrt_s: float
    pos_rw_m_per_sqrt_s: float
    mount_rw_rad_per_sqrt_s: float
    gyro_end_weight: float
    accel_end_weight: float
    cv_accel_noise_density_mps2_per_sqrt_hz: float
    cv_gyro_noise_density_radps_per_sqrt_hz: float
    nhc_lateral_sigma_mps: float
    nhc_vertical_sigma_mps: float | None
    zupt_sigma_mps: float
    speed_scale_sigma: float
    speed_scale_rw_per_sqrt_s: float
    vo_bore_sigma_rad: float = 0.0
    vo_bore_rw_rad_per_sqrt_s: float = 0.0
    vo_bore_pitch: bool = True
    vo_scale_sigma: float = 0.0
    vo_scale_rw_per_sqrt_s: float = 0.0
    vo_drift_sigma_rad_per_m: float = 0.0
    vo_drift_rw_rad_per_m_per_sqrt_s: float = 0.0
    gyro_yaw_noise_density_radps_per_sqrt_hz: float | None = None
