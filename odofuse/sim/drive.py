"""Build and write a synthetic KITTI-raw drive: the scene, its rendered stereo images and
its files.

``generate_drive`` writes ``out_dir/<date>/calib_*.txt`` and
``out_dir/<date>/<date>_drive_<drive>_sync/{image_00,image_01,oxts,speed}`` in the official
layout (``date``, ``drive``: ``geo.*``), so the drive is read by the same loader as real
data (:func:`odofuse.data.loaders.load_kitti_raw`).

- OXTS/IMU samples are exactly ``1 / route.rate_hz`` apart. Images share those timestamps
  unless ``camera.frame_jitter_std_s > 0`` (:mod:`odofuse.sim.route`): then the images are
  rendered at the poses of the camera times, and the drive also holds ``poses_cam0.txt``
  (KITTI poses format, ``T_cam0first_cam0`` at the camera times), the ground truth that
  :func:`odofuse.data.loaders.load_synthetic` reads instead of the OXTS poses.
- Wheel speed: :func:`odofuse.sim.sensors.wheel_speed`, written to ``speed/speed.txt``
  (:mod:`odofuse.io.speed_files`).
- Images: :func:`odofuse.sim.render.render_view` of both cameras (cam1 = cam0 shifted by
  ``+camera.baseline_m`` along cam0 x, rectified, ``R_rect_00 = I``) plus Gaussian sensor
  noise (``camera.noise_std_dn``).
- Calibration errors (``calib_error.*``, :class:`~odofuse.sim.params.CalibErrors`): only
  the written ``calib_*.txt`` carry them. With ``calib_error.cam_imu_deg`` the drive also
  holds ``poses_cam0.txt`` (the true cam0 poses), so the ground truth does not go through
  the written ``T_cam0_imu``.

Independent random streams (``rng.spawn``) feed the motion, the IMU errors, the world,
the image noise and the wheel speed's noise, so :func:`synthetic_scene` rebuilds the same
scene from the same seed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from odofuse.core.geometry import inv_T, make_T
from odofuse.io import kitti
from odofuse.io.speed_files import SPEED_FILE, write_speed
from odofuse.sim.params import SyntheticParams
from odofuse.sim.render import render_view
from odofuse.sim.route import TrueMotion, simulate_motion
from odofuse.sim.scene import build_world
from odofuse.sim.sensors import (
    imu_readings,
    oxts_records,
    synthetic_T_cam0_imu,
    wheel_speed,
    written_T_cam0_imu,
)
from odofuse.sim.world import BoxWorld
from odofuse.vision.image_io import write_gray_png

__all__ = ["CAMERA_POSES_FILE", "GENERATOR_VERSION", "SyntheticScene", "synthetic_scene",
           "render_stereo", "generate_drive"]

_CHUNK_FRAMES = 10  # stereo frames per render task (the progress bar's step)

CAMERA_POSES_FILE = "poses_cam0.txt"
"""Ground truth at the camera times of a drive with frame jitter or a camera-IMU
calibration error (in the drive folder)."""

GENERATOR_VERSION = "3"  # 2: each frame's image noise from its own stream; 3: wheel speed
"""Bump whenever the generator's output for the same parameters and seed changes."""


@dataclass(frozen=True)
class SyntheticScene:
    """Everything a drive is made of, before it is written."""

    params: SyntheticParams
    motion: TrueMotion
    accel_mps2: np.ndarray
    gyro_radps: np.ndarray
    T_cam0_imu: np.ndarray
    world: BoxWorld | None
    noise_rng: np.random.Generator
    speed_mps: np.ndarray | None = None

    @property
    def T_level_cam0(self) -> np.ndarray:
        """(N, 4, 4) true poses of cam0 in the level frame, at the camera times."""
        T = self.motion.T_level_imu if self.motion.T_level_imu_cam is None else \
            self.motion.T_level_imu_cam
        return T @ inv_T(self.T_cam0_imu)

    @property
    def t_cam_s(self) -> np.ndarray:
        """(N,) camera times (s from the first OXTS sample)."""
        return self.motion.t_s if self.motion.t_cam_s is None else self.motion.t_cam_s


# ----------------------------------------------------------------------- scene, render
def synthetic_scene(params: SyntheticParams, rng: np.random.Generator) -> SyntheticScene:
    """Build the drive's motion, IMU readings and world (no files written)."""
    # the fifth child (the wheel speed) leaves the first four as they were
    r_motion, r_imu, r_world, r_noise, r_speed = rng.spawn(5)
    motion = simulate_motion(params, r_motion)
    accel, gyro = imu_readings(motion, params, r_imu)
    speed = wheel_speed(motion, params, r_speed)
    world = None
    if params.camera.render_images:
        world = build_world(motion.path_xy_m, -params.imu.height_m, r_world,
                            params.camera.texture_size_px, terrain=motion.terrain,
                            road=params.route.road)
    return SyntheticScene(params, motion, accel, gyro, synthetic_T_cam0_imu(), world, r_noise,
                          speed)


def render_stereo(scene: SyntheticScene, k: int) -> tuple[np.ndarray, ...]:
    """Noise-free ``(left, right, depth_left_m)`` of frame ``k`` (float32 0..1, depth in m)."""
    if scene.world is None:
        raise ValueError("render_stereo: the scene has no world "
                         "(dataset.synthetic.camera.render_images is false)")
    p = scene.params.camera
    T_w_c0 = scene.T_level_cam0[k]
    left, depth = render_view(scene.world, T_w_c0, p.K, p.image_size_px)
    T_w_c1 = T_w_c0 @ make_T(np.eye(3), np.array([p.baseline_m, 0.0, 0.0]))
    right, _ = render_view(scene.world, T_w_c1, p.K, p.image_size_px)
    return left, right, depth


def _to_u8(img: np.ndarray, std: float, rng: np.random.Generator) -> np.ndarray:
    noisy = img * np.float32(255.0) + np.float32(std) * rng.standard_normal(img.shape,
                                                                            dtype=np.float32)
    return np.clip(np.rint(noisy), 0, 255).astype(np.uint8)


def _write_calib(date_dir: Path, params: SyntheticParams, T_cam0_imu: np.ndarray) -> None:
    """The drive's ``calib_*.txt``, with the ``calib_error`` of ``params``."""
    cam, err = params.camera, params.calib_error
    K = cam.K
    if err.principal_px:
        K[:2, 2] += err.principal_px
    P0 = np.hstack([K, np.zeros((3, 1))])
    P1 = P0.copy()
    baseline_m = cam.baseline_m
    if err.baseline_pct:
        baseline_m = baseline_m * (1.0 + err.baseline_pct / 100.0)
    P1[0, 3] = -cam.fx_px * baseline_m
    kitti.write_cam_to_cam(date_dir / "calib_cam_to_cam.txt", kitti.RectifiedCamCalib(
        cam.image_size_px, P0, P1, np.eye(3)))
    # a KITTI-like velodyne in between: T_cam_velo @ T_velo_imu == T_cam0_imu
    T_velo_imu = make_T(np.eye(3), np.array([-0.81, 0.32, -0.80]))
    kitti.write_rigid_calib(date_dir / "calib_imu_to_velo.txt", T_velo_imu)
    kitti.write_rigid_calib(date_dir / "calib_velo_to_cam.txt",
                            written_T_cam0_imu(params, T_cam0_imu) @ inv_T(T_velo_imu))


def _write_frames(scene: SyntheticScene, frames: np.ndarray, rngs: list[np.random.Generator],
                  dirs: list[Path]) -> int:
    """Render, add sensor noise to and write the stereo PNGs of ``frames`` (a worker's
    share); ``rngs[i]`` is the noise stream of frame ``frames[i]``."""
    std = scene.params.camera.noise_std_dn
    for k, rng in zip(frames, rngs):
        k = int(k)
        left, right = render_stereo(scene, k)[:2]
        for d, img in zip(dirs, (left, right)):
            write_gray_png(d / "data" / f"{k:010d}.png", _to_u8(img, std, rng))
    return len(frames)


def _write_images(scene: SyntheticScene, dirs: list[Path], n_jobs: int,
                  progress: Callable[[int], None] | None) -> None:
    """Write frames 0..n-1 of both cameras with ``n_jobs`` processes.

    Rendering is deterministic and each frame's noise comes from its own child of the
    scene's noise stream, so the files do not depend on the worker count.
    """
    n_frames = scene.params.route.n_frames
    rngs = scene.noise_rng.spawn(n_frames)
    chunks = np.array_split(np.arange(n_frames), -(-n_frames // _CHUNK_FRAMES))
    tell = progress or (lambda n: None)
    if n_jobs <= 1 or n_frames < 8:
        for ks in chunks:
            _write_frames(scene, ks, [rngs[k] for k in ks], dirs)
            tell(len(ks))
        return
    from joblib import Parallel, delayed

    with Parallel(n_jobs=n_jobs, return_as="generator_unordered") as parallel:
        for n in parallel(delayed(_write_frames)(scene, ks, [rngs[k] for k in ks], dirs)
                          for ks in chunks):
            tell(n)


def generate_drive(out_dir: Path, params: SyntheticParams, rng: np.random.Generator,
                   n_jobs: int = 1, progress: Callable[[int], None] | None = None) -> None:
    """Write a complete KITTI-raw drive (calibration, OXTS, wheel speed, stereo images)
    under ``out_dir``.

    The same ``params`` and seed of ``rng`` give byte-identical files, whatever ``n_jobs``
    (processes that render the images). ``progress(n)`` is told each time ``n`` more
    stereo frames are written.
    """
    scene = synthetic_scene(params, rng)
    geo = params.geo
    date_dir = Path(out_dir) / geo.date
    drive_dir = date_dir / f"{geo.date}_drive_{geo.drive}_sync"
    drive_dir.mkdir(parents=True, exist_ok=True)
    _write_calib(date_dir, params, scene.T_cam0_imu)
    t0_ns = np.datetime64(geo.start_time, "ns").astype(np.int64)
    t_ns = t0_ns + np.rint(scene.motion.t_s * 1e9).astype(np.int64)
    rec = oxts_records(scene.motion, scene.accel_mps2, scene.gyro_radps, params)
    kitti.write_oxts(drive_dir / "oxts", rec, t_ns)
    if scene.speed_mps is not None:
        write_speed(drive_dir / SPEED_FILE, t_ns, scene.speed_mps)
    if scene.world is None:
        return
    if scene.motion.t_cam_s is not None:
        t_ns = t0_ns + np.rint(scene.motion.t_cam_s * 1e9).astype(np.int64)
    if scene.motion.t_cam_s is not None or params.calib_error.cam_imu_deg:
        T = scene.T_level_cam0
        kitti.write_poses(drive_dir / CAMERA_POSES_FILE, inv_T(T[0]) @ T)
    dirs = [drive_dir / name for name in ("image_00", "image_01")]
    for d in dirs:
        (d / "data").mkdir(parents=True, exist_ok=True)
        kitti.write_raw_timestamps(d / "timestamps.txt", t_ns)
    _write_images(scene, dirs, n_jobs, progress)
