"""Metrics: against evo 1.38, against the KITTI devkit (compiled C++ transcription), and
synthetic cases with known answers."""

from __future__ import annotations

import copy
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from odofuse.core import metrics as M
from odofuse.core._align import umeyama
from odofuse.core.geometry import make_T, so3_exp
from odofuse.core.kitti_devkit import KITTI_SEGMENT_LENGTHS_M, kitti_segment_errors
from odofuse.core.standard_metrics import POSITION_KEYS, MetricsParams, standard_metrics
from odofuse.core.thesis_metrics import common_frame_rms, thesis_metrics
from odofuse.core.types import Trajectory
from odofuse.errors import OdofuseError
from odofuse.io.trajectory_files import read_kitti_trajectory

evo_metrics = pytest.importorskip("evo.core.metrics")
evo_file = pytest.importorskip("evo.tools.file_interface")
evo_sync = pytest.importorskip("evo.core.sync")
evo_traj = pytest.importorskip("evo.core.trajectory")

NAMES = ("ORB", "SPTAM")
# KITTI devkit (evaluate_odometry.cpp, float arithmetic) on sequence 00, saveStats output:
# mean t_err (m/m) and mean r_err (rad/m) over all 100..800 m segments.
DEVKIT_STATS = {"ORB": (0.0069973371, 4.421829e-05), "SPTAM": (0.0148696555, 9.73420028e-05)}


# --------------------------------------------------------------------------- fixtures
@pytest.fixture(scope="module")
def kitti00(kitti_root: Path) -> dict:
    gt_path = kitti_root / "odometry/dataset/poses/00.txt"
    out = {
        "gt_path": gt_path,
        "gt": read_kitti_trajectory(gt_path),
        "evo_gt": evo_file.read_kitti_poses_file(str(gt_path)),
    }
    for name in NAMES:
        p = kitti_root / f"reference/KITTI_00_{name}.txt"
        out[name] = read_kitti_trajectory(p)
        out[f"evo_{name}"] = evo_file.read_kitti_poses_file(str(p))
        out[f"path_{name}"] = p
    return out


def _random_traj(rng: np.random.Generator, n: int = 200, world: str = "world") -> Trajectory:
    """A smooth random drive: yaw random walk, forward speed ~10 m/s, small pitch/roll."""
    yaw = np.cumsum(rng.normal(0, 0.02, n))
    rv = np.column_stack([rng.normal(0, 0.01, n), rng.normal(0, 0.01, n), yaw])
    R = so3_exp(rv)
    step = np.column_stack([np.cos(yaw), np.sin(yaw), rng.normal(0, 0.01, n)]) * 1.0
    p = np.cumsum(step, axis=0)
    return Trajectory(np.arange(n) * 0.1, make_T(R, p), world, "imu")


def _perturb(traj: Trajectory, rng: np.random.Generator, sp: float = 0.1, sr: float = 0.01):
    T = traj.T_world_body.copy()
    T[:, :3, 3] += rng.normal(0, sp, (len(T), 3))
    T[:, :3, :3] = T[:, :3, :3] @ so3_exp(rng.normal(0, sr, (len(T), 3)))
    return Trajectory(traj.t_s, T, traj.world, traj.body)


def _to_evo(traj: Trajectory):
    return evo_traj.PoseTrajectory3D(poses_se3=list(traj.T_world_body), timestamps=traj.t_s)


# --------------------------------------------------------------------------- evo, KITTI 00
@pytest.mark.kitti
@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("align", ["none", "se3", "sim3"])
def test_ate_equals_evo(kitti00: dict, name: str, align: str) -> None:
    ref, est = kitti00["evo_gt"], copy.deepcopy(kitti00[f"evo_{name}"])
    if align != "none":
        est.align(ref, correct_scale=align == "sim3")
    ape = evo_metrics.APE(evo_metrics.PoseRelation.translation_part)
    ape.process_data((ref, est))
    ours = M.ate(kitti00[name], kitti00["gt"], align)
    for stat in ("rmse", "mean", "median", "max", "std"):
        expected = ape.get_statistic(getattr(evo_metrics.StatisticsType, stat))
        assert ours[f"ate_{align}_{stat}_m"] == pytest.approx(expected, abs=1e-6)


@pytest.mark.kitti
def test_ate_align_first_n_and_origin_equal_evo(kitti00: dict) -> None:
    ref = kitti00["evo_gt"]
    est = copy.deepcopy(kitti00["evo_ORB"])
    est.align(ref, correct_scale=False, n=100)
    ape = evo_metrics.APE(evo_metrics.PoseRelation.translation_part)
    ape.process_data((ref, est))
    ours = M.ate(kitti00["ORB"], kitti00["gt"], "se3", align_first_n=100)
    assert ours["ate_se3_rmse_m"] == pytest.approx(
        ape.get_statistic(evo_metrics.StatisticsType.rmse), abs=1e-6
    )
    est = copy.deepcopy(kitti00["evo_SPTAM"])
    est.align_origin(ref)
    ape.process_data((ref, est))
    ours = M.ate(kitti00["SPTAM"], kitti00["gt"], "origin")
    assert ours["ate_origin_rmse_m"] == pytest.approx(
        ape.get_statistic(evo_metrics.StatisticsType.rmse), abs=1e-6
    )


@pytest.mark.kitti
@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize(("delta", "unit"), [(1, "frames"), (10, "frames"), (100.0, "m")])
def test_rpe_equals_evo(kitti00: dict, name: str, delta: float, unit: str) -> None:
    ref, est = kitti00["evo_gt"], kitti00[f"evo_{name}"]
    evo_unit = evo_metrics.Unit.frames if unit == "frames" else evo_metrics.Unit.meters
    ours = M.rpe(kitti00[name], kitti00["gt"], delta, unit)
    for rel, key in (
        (evo_metrics.PoseRelation.translation_part, "trans_m"),
        (evo_metrics.PoseRelation.rotation_angle_rad, "rot_rad"),
    ):
        r = evo_metrics.RPE(rel, delta, evo_unit)
        r.process_data((ref, est))
        assert len(r.error) == len(ours[key])
        np.testing.assert_allclose(ours[key], r.error, rtol=0, atol=1e-6)
    np.testing.assert_array_equal(ours["j"], r.delta_ids)


def test_rpe_all_pairs_by_distance_equals_evo() -> None:
    rng = np.random.default_rng(3)
    ref = _random_traj(rng, 300)
    est = _perturb(ref, rng, 0.05, 0.005)
    ours = M.rpe(est, ref, 20.0, "m", all_pairs=True)
    r = evo_metrics.RPE(
        evo_metrics.PoseRelation.translation_part, 20.0, evo_metrics.Unit.meters, all_pairs=True
    )
    r.process_data((_to_evo(ref), _to_evo(est)))
    np.testing.assert_allclose(ours["trans_m"], r.error, atol=1e-9)


# --------------------------------------------------------------------------- KITTI devkit
@pytest.mark.kitti
@pytest.mark.parametrize("name", NAMES)
def test_kitti_segment_errors_equal_devkit_stats(kitti00: dict, name: str) -> None:
    seg = kitti_segment_errors(kitti00[name], kitti00["gt"])
    t_ref, r_ref = DEVKIT_STATS[name]
    assert seg.t_err_pct == pytest.approx(t_ref * 100, rel=1e-6)
    assert seg.r_err_deg_per_100m == pytest.approx(r_ref * 100 * 180 / np.pi, rel=1e-6)
    assert len(seg.length_m) == 3283
    seg64 = kitti_segment_errors(kitti00[name], kitti00["gt"], precision="float64")
    np.testing.assert_array_equal(seg64.last_frame, seg.last_frame)
    assert seg64.t_err_pct == pytest.approx(seg.t_err_pct, rel=1e-5)
    assert seg64.r_err_deg_per_100m == pytest.approx(seg.r_err_deg_per_100m, rel=1e-3)


_DEVKIT_CPP = r"""
// calcSequenceErrors of KITTI devkit_odometry evaluate_odometry.cpp, transcribed;
// Matrix replaced by a 4x4 double array with a Gauss-Jordan Matrix::inv.
#include <cmath>
#include <cstdio>
#include <vector>
#include <algorithm>
using namespace std;
struct M { double v[4][4]; };
static M eye() { M m; for (int i=0;i<4;i++) for (int j=0;j<4;j++) m.v[i][j] = i==j; return m; }
static M mul(const M&a, const M&b) { M c; for (int i=0;i<4;i++) for (int j=0;j<4;j++) {
  double s=0; for (int k=0;k<4;k++) s+=a.v[i][k]*b.v[k][j]; c.v[i][j]=s; } return c; }
static M inv(M a) { M b=eye(); for (int c=0;c<4;c++) { int p=c;
  for (int r=c+1;r<4;r++) if (fabs(a.v[r][c])>fabs(a.v[p][c])) p=r;
  for (int k=0;k<4;k++) { swap(a.v[c][k],a.v[p][k]); swap(b.v[c][k],b.v[p][k]); }
  double d=a.v[c][c]; for (int k=0;k<4;k++) { a.v[c][k]/=d; b.v[c][k]/=d; }
  for (int r=0;r<4;r++) if (r!=c) { double f=a.v[r][c];
    for (int k=0;k<4;k++) { a.v[r][k]-=f*a.v[c][k]; b.v[r][k]-=f*b.v[c][k]; } } } return b; }
static vector<M> load(const char* fn) { vector<M> ps; FILE* fp=fopen(fn,"r");
  while (!feof(fp)) { M P=eye(); if (fscanf(fp,"%lf %lf %lf %lf %lf %lf %lf %lf %lf %lf %lf %lf",
    &P.v[0][0],&P.v[0][1],&P.v[0][2],&P.v[0][3],&P.v[1][0],&P.v[1][1],&P.v[1][2],&P.v[1][3],
    &P.v[2][0],&P.v[2][1],&P.v[2][2],&P.v[2][3])==12) ps.push_back(P); } fclose(fp); return ps; }
float lengths[] = {100,200,300,400,500,600,700,800};
int32_t num_lengths = 8;
vector<float> trajectoryDistances(vector<M>& poses) {
  vector<float> dist; dist.push_back(0);
  for (size_t i=1; i<poses.size(); i++) { M P1 = poses[i-1]; M P2 = poses[i];
    float dx = P1.v[0][3]-P2.v[0][3]; float dy = P1.v[1][3]-P2.v[1][3];
    float dz = P1.v[2][3]-P2.v[2][3]; dist.push_back(dist[i-1]+sqrt(dx*dx+dy*dy+dz*dz)); }
  return dist; }
int32_t lastFrameFromSegmentLength(vector<float>& dist, int32_t first_frame, float len) {
  for (size_t i=first_frame; i<dist.size(); i++) if (dist[i]>dist[first_frame]+len) return i;
  return -1; }
inline float rotationError(M& e) { float a=e.v[0][0], b=e.v[1][1], c=e.v[2][2];
  float d = 0.5*(a+b+c-1.0); return acos(max(min(d,1.0f),-1.0f)); }
inline float translationError(M& e) { float dx=e.v[0][3], dy=e.v[1][3], dz=e.v[2][3];
  return sqrt(dx*dx+dy*dy+dz*dz); }
int main(int argc, char** argv) {
  vector<M> gt = load(argv[1]), res = load(argv[2]);
  vector<float> dist = trajectoryDistances(gt);
  for (int32_t first_frame=0; first_frame<(int32_t)gt.size(); first_frame+=10)
    for (int32_t i=0; i<num_lengths; i++) { float len = lengths[i];
      int32_t last_frame = lastFrameFromSegmentLength(dist, first_frame, len);
      if (last_frame==-1) continue;
      M dg = mul(inv(gt[first_frame]), gt[last_frame]);
      M dr = mul(inv(res[first_frame]), res[last_frame]);
      M e = mul(inv(dr), dg);
      printf("%d %d %.9g %.9g %.9g\n", first_frame, last_frame, len,
             translationError(e)/len, rotationError(e)/len); }
}
"""


@pytest.mark.kitti
def test_kitti_segment_errors_equal_compiled_devkit(kitti00: dict, tmp_path: Path) -> None:
    cxx = shutil.which("g++") or shutil.which("c++")
    if cxx is None:
        pytest.skip("no C++ compiler to build the devkit transcription")
    src, exe = tmp_path / "eval.cpp", tmp_path / "eval"
    src.write_text(_DEVKIT_CPP)
    subprocess.run([cxx, "-O2", "-o", str(exe), str(src)], check=True, timeout=120)
    for name in NAMES:
        out = subprocess.run(
            [str(exe), str(kitti00["gt_path"]), str(kitti00[f"path_{name}"])],
            check=True,
            capture_output=True,
            text=True,
            timeout=60,
        ).stdout
        dev = np.loadtxt(out.splitlines())
        seg = kitti_segment_errors(kitti00[name], kitti00["gt"])
        np.testing.assert_array_equal(seg.first_frame, dev[:, 0])
        np.testing.assert_array_equal(seg.last_frame, dev[:, 1])
        np.testing.assert_allclose(seg.t_err_per_m, dev[:, 3], rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(seg.r_err_rad_per_m, dev[:, 4], rtol=1e-6, atol=1e-9)


def test_kitti_segment_errors_known_answer() -> None:
    """Straight 1 km drive at 1 m/frame, estimate 1 % too long: t_err = 1 %, r_err = 0."""
    n = 1001
    p = np.column_stack([np.zeros(n), np.zeros(n), np.arange(n, dtype=float)])
    ref = Trajectory(np.arange(n) * 0.1, make_T(np.broadcast_to(np.eye(3), (n, 3, 3)), p))
    est = Trajectory(ref.t_s, make_T(ref.R_world_body, p * 1.01))
    seg = kitti_segment_errors(est, ref, precision="float64")
    # first frame whose distance exceeds len: len + 1 frames on
    assert np.all(seg.last_frame - seg.first_frame == seg.length_m + 1)
    np.testing.assert_allclose(seg.t_err_per_m, 0.01 * (seg.length_m + 1) / seg.length_m)
    assert seg.r_err_deg_per_100m == 0.0
    assert set(seg.by_length()) == set(map(float, KITTI_SEGMENT_LENGTHS_M))


def test_kitti_nan_when_shorter_than_100m() -> None:
    rng = np.random.default_rng(0)
    ref = _random_traj(rng, 50)  # 49 m
    m = standard_metrics(_perturb(ref, rng), ref)
    assert np.isnan(m["kitti_t_err_pct"]) and np.isnan(m["kitti_r_err_deg_per_100m"])
    assert np.isfinite(m["ate_se3_rmse_m"])


# --------------------------------------------------------------------------- synthetic
def test_identical_trajectories_give_zero() -> None:
    ref = _random_traj(np.random.default_rng(1), 300)
    m = standard_metrics(ref, ref)
    for key, val in m.items():
        if key in ("n_poses", "path_length_m") or key.endswith("_scale"):
            continue
        assert val == pytest.approx(0.0, abs=1e-6), key
    assert m["ate_sim3_scale"] == pytest.approx(1.0)


@pytest.mark.parametrize("seed", range(5))
def test_umeyama_recovers_random_similarity(seed: int) -> None:
    rng = np.random.default_rng(seed)
    x = rng.normal(0, 10, (50, 3))
    R, t, s = so3_exp(rng.normal(0, 1, 3)), rng.normal(0, 5, 3), float(rng.uniform(0.5, 2))
    y = s * x @ R.T + t
    sim = umeyama(x, y, with_scale=True)
    np.testing.assert_allclose(sim.R, R, atol=1e-9)
    np.testing.assert_allclose(sim.t_m, t, atol=1e-9)
    assert sim.scale == pytest.approx(s)
    assert umeyama(x, y, with_scale=False).scale == 1.0


@pytest.mark.parametrize("seed", range(3))
def test_se3_and_sim3_alignment_remove_a_rigid_or_similarity_offset(seed: int) -> None:
    rng = np.random.default_rng(seed)
    ref = _random_traj(rng, 200)
    G = make_T(so3_exp(rng.normal(0, 1, 3)), rng.normal(0, 20, 3))
    est = Trajectory(ref.t_s, G @ ref.T_world_body)
    assert M.ate(est, ref, "se3")["ate_se3_rmse_m"] < 1e-8
    assert M.ate(est, ref, "origin")["ate_origin_rmse_m"] < 1e-8
    assert M.ate(est, ref, "none")["ate_none_rmse_m"] > 1.0
    T = ref.T_world_body.copy()
    T[:, :3, 3] *= 0.5
    est_s = Trajectory(ref.t_s, G @ T)
    res = M.ate(est_s, ref, "sim3")
    assert res["ate_sim3_rmse_m"] < 1e-8 and res["ate_sim3_scale"] == pytest.approx(2.0)
    assert M.ate(est_s, ref, "se3")["ate_se3_rmse_m"] > 1.0


def test_ate_equals_evo_on_random_drive() -> None:
    rng = np.random.default_rng(7)
    ref = _random_traj(rng, 150)
    est = _perturb(ref, rng, 0.3, 0.02)
    e_ref, e_est = _to_evo(ref), _to_evo(est)
    e_est.align(e_ref, correct_scale=True)
    ape = evo_metrics.APE(evo_metrics.PoseRelation.rotation_angle_deg)
    ape.process_data((e_ref, e_est))
    ours = M.ate(est, ref, "sim3")
    assert ours["ate_sim3_rot_rmse_deg"] == pytest.approx(
        ape.get_statistic(evo_metrics.StatisticsType.rmse), abs=1e-6
    )


def test_associate_by_time_equals_evo() -> None:
    rng = np.random.default_rng(5)
    ref = _random_traj(rng, 200)
    keep = np.sort(rng.choice(200, 120, replace=False))
    jitter = rng.uniform(-0.02, 0.02, 120)
    est = Trajectory(ref.t_s[keep] + jitter, ref.T_world_body[keep])
    a, b = M.associate_by_time(est, ref, max_diff_s=0.01)
    ea, eb = evo_sync.associate_trajectories(_to_evo(est), _to_evo(ref), max_diff=0.01)
    np.testing.assert_array_equal(a.t_s, ea.timestamps)
    np.testing.assert_array_equal(b.t_s, eb.timestamps)
    assert len(a) == len(b) < 120
    with pytest.raises(OdofuseError, match="no timestamps"):
        M.associate_by_time(Trajectory(ref.t_s + 100, ref.T_world_body), ref)


def test_thesis_metrics_known_offsets() -> None:
    """Constant 3-4-0 m offset: RMS 5 m, std 0; constant 0.1 rad yaw: RMS 0.1 rad."""
    rng = np.random.default_rng(2)
    ref = _random_traj(rng, 100)
    T = ref.T_world_body.copy()
    T[:, :3, 3] += [3.0, 4.0, 0.0]
    m = thesis_metrics(Trajectory(ref.t_s, T, ref.world), ref)
    assert m["position_rms_m"] == pytest.approx(5.0)
    assert m["position_rms_2d_m"] == pytest.approx(5.0)
    assert m["position_err_std_m"] == pytest.approx(0.0, abs=1e-9)
    assert m["position_step_err_std_m"] == pytest.approx(0.0, abs=1e-9)
    assert m["orientation_rms_rad"] == pytest.approx(0.0, abs=1e-9)
    T[:, :3, :3] = so3_exp(np.array([0, 0, 0.1])) @ T[:, :3, :3]
    m = thesis_metrics(Trajectory(ref.t_s, T, ref.world), ref)
    assert m["orientation_rms_rad"] == pytest.approx(0.1)
    assert m["heading_rms_rad"] == pytest.approx(0.1)
    assert m["orientation_step_err_std_rad"] == pytest.approx(0.0, abs=1e-9)


def test_thesis_std_matches_noise_sigma() -> None:
    rng = np.random.default_rng(11)
    ref = _random_traj(rng, 4000)
    m = thesis_metrics(_perturb(ref, rng, sp=0.2, sr=0.01), ref)
    assert m["position_err_std_m"] == pytest.approx(0.2, rel=0.05)
    assert m["orientation_err_std_rad"] == pytest.approx(0.01, rel=0.05)
    assert m["position_rms_m"] == pytest.approx(0.2 * np.sqrt(3), rel=0.05)


def test_heading_error_sign_and_camera_world() -> None:
    n = 20
    R = np.broadcast_to(np.eye(3), (n, 3, 3))
    p = np.column_stack([np.zeros(n), np.zeros(n), np.arange(n, dtype=float)])
    ref = Trajectory(np.arange(n) * 0.1, make_T(R, p), "cam0_first", "cam0")
    assert M.infer_vertical_axis(ref) == 1
    est = Trajectory(ref.t_s, make_T(so3_exp(np.array([0.0, -0.2, 0.0])) @ R, p), ref.world)
    np.testing.assert_allclose(M.heading_error_rad(est, ref), -0.2)
    np.testing.assert_allclose(M.heading_error_rad(est, ref, vertical_axis=2), 0.0, atol=1e-12)


def test_heading_end_error_is_the_last_poses_absolute_heading_error() -> None:
    """A yaw error growing to -3 deg at the last pose, 5 deg earlier: the end figure is 3 deg
    (the last pose's, absolute), not the RMS nor the largest."""
    rng = np.random.default_rng(8)
    ref = _random_traj(rng, 100)
    yaw = np.linspace(0.0, np.radians(-3.0), 100)
    yaw[50] = np.radians(5.0)
    T = ref.T_world_body.copy()
    T[:, :3, :3] = so3_exp(np.column_stack([np.zeros((100, 2)), yaw])) @ T[:, :3, :3]
    m = standard_metrics(Trajectory(ref.t_s, T, ref.world, ref.body), ref)
    assert m["heading_end_error_deg"] == pytest.approx(3.0, abs=1e-9)
    assert standard_metrics(ref, ref)["heading_end_error_deg"] == pytest.approx(0.0, abs=1e-9)


def test_drift_pct() -> None:
    n = 101
    p = np.column_stack([np.arange(n, dtype=float), np.zeros(n), np.zeros(n)])
    R = np.broadcast_to(np.eye(3), (n, 3, 3))
    ref = Trajectory(np.arange(n) * 0.1, make_T(R, p))
    q = p.copy()
    q[-1, 1] = 2.0  # 2 m off at the end of a 100 m path
    assert M.drift_pct(Trajectory(ref.t_s, make_T(R, q)), ref) == pytest.approx(2.0)


def test_errors_on_bad_input() -> None:
    ref = _random_traj(np.random.default_rng(0), 30)
    with pytest.raises(OdofuseError, match="associate"):
        M.ate(ref.slice(slice(0, 10)), ref)
    with pytest.raises(OdofuseError, match="unknown align"):
        M.ate(ref, ref, "sim2")  # type: ignore[arg-type]
    with pytest.raises(OdofuseError, match="delta_unit"):
        M.rpe(ref, ref, 1, "deg")  # type: ignore[arg-type]


def test_common_frame_rms_uses_only_frames_every_model_has() -> None:
    n = 10
    t = np.arange(n) * 0.1
    ref = Trajectory(t, np.tile(np.eye(4), (n, 1, 1)))
    big = np.tile(np.eye(4), (n, 1, 1))
    big[:4, 0, 3] = 5.0  # a model wrong only on frames 0-3
    full = Trajectory(t, big)
    small = np.tile(np.eye(4), (n - 4, 1, 1))
    small[:, 0, 3] = 0.1  # a model without frames 0-3
    late = Trajectory(t[4:], small)
    out, n_common = common_frame_rms({"full": (full, ref), "late": (late, ref.slice(np.s_[4:]))})
    assert n_common == n - 4
    assert out["full"] == pytest.approx(0.0)
    assert out["late"] == pytest.approx(0.1)
    with pytest.raises(OdofuseError):
        common_frame_rms({"bad": (full, ref.slice(np.s_[1:]))})
    assert common_frame_rms({}) == ({}, 0)


@pytest.mark.parametrize("seed", range(5))
def test_anchor_at_first_moves_the_estimate_rigidly_onto_the_reference(seed: int) -> None:
    rng = np.random.default_rng(seed)
    truth = _random_traj(rng, 60)
    est = _perturb(truth, rng)
    k = int(rng.integers(1, 30))
    ref = truth.slice(slice(k, None))  # the first k poses of the truth are not trusted
    anchored = M.anchor_at_first(est, ref)
    np.testing.assert_allclose(anchored.T_world_body[k], ref.T_world_body[0], atol=1e-12)
    # the estimate's own relative motion is unchanged
    rel = np.linalg.inv(est.T_world_body[:-1]) @ est.T_world_body[1:]
    rel_a = np.linalg.inv(anchored.T_world_body[:-1]) @ anchored.T_world_body[1:]
    np.testing.assert_allclose(rel_a, rel, atol=1e-9)
    np.testing.assert_array_equal(anchored.t_s, est.t_s)
    # an estimate anchored where the truth is offset rigidly from it scores what it drifts,
    # not the offset
    offset = make_T(so3_exp(rng.normal(0, 0.3, 3)), rng.normal(0, 5.0, 3))
    moved = Trajectory(truth.t_s, offset @ truth.T_world_body, truth.world, truth.body)
    np.testing.assert_allclose(M.anchor_at_first(moved, ref).T_world_body[k:],
                               ref.T_world_body, atol=1e-9)


def test_anchor_at_first_needs_a_pose_at_the_reference_start() -> None:
    rng = np.random.default_rng(0)
    truth = _random_traj(rng, 20)
    late = Trajectory(truth.t_s + 100.0, truth.T_world_body)
    with pytest.raises(OdofuseError, match="anchor_at_first: no pose within"):
        M.anchor_at_first(late, truth)


def test_metrics_params_name_a_bad_filled_truth_choice() -> None:
    assert MetricsParams().filled_truth == "drop"
    with pytest.raises(OdofuseError, match="metrics.filled_truth: must be one of drop, keep"):
        MetricsParams(filled_truth="ignore")


def test_a_reference_of_positions_only_keeps_the_figures_of_its_positions() -> None:
    """``orientation=False``: the figures are :data:`POSITION_KEYS`, each equal to what the
    true rotations give; every figure left out changes when the reference's rotations are
    replaced by the identity (it needs them), every one kept does not."""
    rng = np.random.default_rng(4)
    ref = _random_traj(rng, 300)
    est = _perturb(ref, rng, 0.3, 0.02)
    bare = Trajectory(ref.t_s, make_T(np.broadcast_to(np.eye(3), (300, 3, 3)), ref.p_world_m),
                      ref.world, ref.body)
    lengths = (50.0, 100.0)  # the path is 300 m: the segment errors are figures here
    full = standard_metrics(est, ref, kitti_lengths_m=lengths)
    wrong = standard_metrics(est, bare, kitti_lengths_m=lengths)
    kept = standard_metrics(est, bare, kitti_lengths_m=lengths, orientation=False)
    assert set(kept) == POSITION_KEYS
    assert all(np.isfinite(v) for v in full.values())
    changed = {k for k in full if not np.isclose(full[k], wrong[k], rtol=1e-9, atol=1e-12)}
    assert changed == set(full) - POSITION_KEYS
    for key, value in kept.items():
        assert value == pytest.approx(full[key], rel=1e-12, abs=1e-12), key
