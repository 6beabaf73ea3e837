"""Vision + IMU on real KITTI data: raw 2011_09_26_drive_0039.

160 synced stereo frames with their OXTS records (137 m). The first test needs no VO: it
pins the finding that the OXTS rate of a synced record is the mean over the interval that
ends there (``fusion.joint.vo.gyro_end_weight``), on 0039 and on drive 0020. The second runs
the KLT VO preset (fast) and the joint filter, sigmas from ground truth as
``sigma=ground_truth`` does; bounds are about 1.25x what was measured.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from odofuse.core.geometry import inv_T, so3_exp, so3_log
from odofuse.data.loaders import load_kitti_raw

pytestmark = pytest.mark.kitti


def _gyro_vs_attitude_deg(root: Path, date: str, drive: str, end_weight: float,
                          first: int = 0) -> float:
    from odofuse.core.geodesy import oxts_to_T_level_imu
    from odofuse.io import kitti

    oxts = root / "raw" / date / f"{date}_drive_{drive}_sync" / "oxts"
    rec = kitti.read_oxts(oxts)[first:]
    t_s = kitti.read_raw_timestamps_ns(oxts / "timestamps.txt")[first:] * 1e-9
    R = oxts_to_T_level_imu(rec[:, 0:3], rec[:, 3:6])[:, :3, :3]
    w = rec[:, 17:20]
    inc = ((1.0 - end_weight) * w[:-1] + end_weight * w[1:]) * np.diff(t_s)[:, None]
    err = [np.linalg.norm(so3_log((R[k].T @ R[k + 1]).T @ so3_exp(inc[k])))
           for k in range(len(inc))]
    return float(np.degrees(np.sqrt(np.mean(np.square(err)))))


def test_oxts_rates_are_interval_means(kitti_root: Path) -> None:
    # measured: 0039 trapezoid 0.148, end sample 0.053 deg; 0020 (records 13-, after
    # the gap fill) 0.076 / 0.024 deg
    trap = _gyro_vs_attitude_deg(kitti_root, "2011_09_26", "0039", 0.5)
    end = _gyro_vs_attitude_deg(kitti_root, "2011_09_26", "0039", 1.0)
    assert end <= 0.066 and trap >= 2.0 * end, (trap, end)
    trap = _gyro_vs_attitude_deg(kitti_root, "2011_09_30", "0020", 0.5, first=13)
    end = _gyro_vs_attitude_deg(kitti_root, "2011_09_30", "0020", 1.0, first=13)
    assert end <= 0.030 and trap >= 2.4 * end, (trap, end)


def test_vision_imu_rotation_beats_vision_on_drive_0039(kitti_root: Path) -> None:
    import cv2

    from odofuse.core.gnss import GpsParams, simulate_gps
    from odofuse.core.imu import ImuParams, run_dead_reckoning
    from odofuse.core.kitti_devkit import kitti_segment_errors
    from odofuse.core.metrics import rpe
    from odofuse.core.sigma import sigma_from_ground_truth
    from odofuse.core.types import Trajectory
    from odofuse.fusion.inputs import FusionInputs
    from odofuse.fusion.joint import JointParams, VoUpdate, run_joint
    from odofuse.pipeline.presets import vision_preset
    from odofuse.vision.vo import run_vo

    cv2.setNumThreads(2)
    seq = load_kitti_raw(kitti_root / "raw", "2011_09_26", "0039")
    gt = seq.require_ground_truth()
    res = run_vo(seq.require_frames(), seq.require_calib(), *vision_preset("klt"))
    vo = Trajectory(gt.t_s, res.T_first_cam0(), gt.world, gt.body)
    gps = simulate_gps(seq.gps, GpsParams(sigma_m=1.5), np.random.default_rng(0))
    dr = run_dead_reckoning(seq.imu, ImuParams(), gps=gps)
    sig = sigma_from_ground_truth(vo, gt, "relative")
    assert sig.position_axes_m is not None
    T_ci = seq.calib.T_cam0_imu
    # against the nearest OXTS record (up to 5 ms off the image) instead of the truth at the
    # image's time, VO's along-track (cam0 z) error looks 4x larger: it is the truth's
    from odofuse.core.geodesy import oxts_to_T_level_imu
    from odofuse.io import kitti

    rec = kitti.read_oxts(kitti_root / "raw" / "2011_09_26" / "2011_09_26_drive_0039_sync"
                          / "oxts")
    T_li = oxts_to_T_level_imu(rec[:, 0:3], rec[:, 3:6])
    nearest = Trajectory(gt.t_s, T_ci @ inv_T(T_li[0]) @ T_li @ inv_T(T_ci), gt.world, gt.body)
    sig_nearest = sigma_from_ground_truth(vo, nearest, "relative")
    # measured: cam0 z 0.0103 m at the image's time, 0.040 m at the nearest record
    assert sig.position_axes_m[2] <= 1.25 * 0.0103, sig.position_axes_m
    assert sig_nearest.position_axes_m[2] > 3.0 * sig.position_axes_m[2], (
        sig_nearest.position_axes_m, sig.position_axes_m)
    inputs = FusionInputs(seq.t_s, dr.init, {"vision": sig}, imu=seq.imu,
                          vo_T_prev_curr=res.T_prev_curr, vo_failed=res.failed,
                          T_cam0_imu=T_ci)

    def in_cam0(T_level_imu: np.ndarray) -> Trajectory:
        T = T_ci @ inv_T(T_level_imu[0]) @ T_level_imu @ inv_T(T_ci)
        return Trajectory(gt.t_s, T, gt.world, gt.body)

    def figures(est: Trajectory) -> tuple[float, float]:
        rot = rpe(est, gt)["rot_rad"]
        t_err = float(np.mean(kitti_segment_errors(est, gt).t_err_per_m))
        return 100.0 * t_err, float(np.degrees(np.sqrt(np.mean(rot**2))))

    t_vo, r_vo = figures(vo)
    fused = run_joint(inputs, JointParams(), frozenset({"imu", "vision"}))
    t_f, r_f = figures(in_cam0(fused.trajectory.T_world_body))
    old = run_joint(inputs, JointParams(vo=VoUpdate(gyro_end_weight=0.5,
                                                    gyro_noise_density_radps_per_sqrt_hz=3e-4)),
                    frozenset({"imu", "vision"}))
    _, r_old = figures(in_cam0(old.trajectory.T_world_body))
    # measured against the truth at the images' times: VO t_err 0.424 %, RPE rot 0.0461 deg;
    # fused 0.490 %, 0.0403 deg; the former defaults 0.140 deg (the gyro's trapezoid error)
    assert r_f < r_vo, (r_f, r_vo)
    assert r_old > 2.7 * r_f, (r_old, r_f)  # 3.47
    assert t_f <= 1.25 * 0.490, t_f
