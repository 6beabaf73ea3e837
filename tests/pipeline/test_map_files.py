"""A run on a drive with GPS writes every track in WGS84 (``trajectories/tracks.geojson``
and ``tracks.kml``) where the fixes and the truth put them."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from odofuse.core.geodesy import lla_to_level_m
from odofuse.io.geo_files import read_geojson, read_kml
from odofuse.pipeline.app import _trajectory_files, execute, run_and_write
from tests.pipeline.conftest import compose_plain

ATOL_DEG = 6e-10  # the files' 9 decimals of a degree (0.1 mm)


def _features(run: Path) -> dict[str, dict]:
    doc = json.loads((run / "trajectories" / "tracks.geojson").read_text())
    assert doc["type"] == "FeatureCollection"
    return {f["properties"]["name"]: f for f in doc["features"]}


def _same_in_kml(run: Path) -> None:
    gj, kml = (read_geojson(run / "trajectories" / "tracks.geojson"),
               read_kml(run / "trajectories" / "tracks.kml"))
    assert [t.name for t in kml] == [t.name for t in gj]
    for a, b in zip(gj, kml):
        for p, q in zip(a.parts, b.parts, strict=True):
            np.testing.assert_array_equal(p, q)


def test_synthetic_run_writes_every_track_on_the_map(shared_cache: Path, tmp_path: Path) -> None:
    plain = compose_plain(shared_cache)
    run_and_write(plain, tmp_path)
    arts, _ = execute(plain, ("metrics",))
    feats = _features(tmp_path)
    assert set(feats) == {*arts["metrics"]["models"], "ground_truth"}
    for name, feat in feats.items():
        assert feat["geometry"]["type"] == "LineString", name
        lon, lat, _ = np.asarray(feat["geometry"]["coordinates"]).T  # RFC 7946: lon, lat
        assert np.all(np.abs(lon - 8.4) < 0.01) and np.all(np.abs(lat - 49.0) < 0.01), name
    _same_in_kml(tmp_path)
    # the ground truth (cam0) sits the cam0-IMU lever arm from the true IMU positions
    ds = arts["dataset"]
    gt = np.asarray(feats["ground_truth"]["geometry"]["coordinates"])[:, [1, 0, 2]]
    d_m = np.linalg.norm(lla_to_level_m(gt, ds.gps.lla_deg_deg_m[0]) - ds.gps.p_enu_m, axis=1)
    np.testing.assert_allclose(d_m, np.linalg.norm(ds.calib.T_cam0_imu[:3, 3]), atol=1e-3)


def test_track_with_a_gap_is_not_drawn_across_it(shared_cache: Path, tmp_path: Path) -> None:
    run_and_write(compose_plain(shared_cache, ["sensors=imu_gps", "gps.outages_s=[[2,3]]"]),
                  tmp_path)
    feats = _features(tmp_path)
    gps = feats["gps"]["geometry"]
    assert gps["type"] == "MultiLineString" and len(gps["coordinates"]) == 2
    assert feats["imu_gps"]["geometry"]["type"] == "LineString"
    _same_in_kml(tmp_path)


def test_no_map_without_gps() -> None:
    assert not any(k.endswith((".geojson", ".kml"))
                   for k in _trajectory_files({"trajectories": {}, "geo": None}))


@pytest.mark.kitti
def test_raw_drive_tracks_sit_on_the_fixes_and_the_oxts(kitti_root: Path,
                                                        tmp_path: Path) -> None:
    """Drive 0020, IMU+GPS (level frame): the GPS line passes through the fixes it was made
    of, and the ground truth through the OXTS records (12-end; 0-11 were filled in)."""
    plain = compose_plain(tmp_path / "out", [
        "dataset=kitti_raw", f"dataset.root={kitti_root / 'raw'}", "dataset.date=2011_09_30",
        "dataset.drive=0020", "sensors=imu_gps", "gps.sigma_m=1.5"])
    run = tmp_path / "run"
    run_and_write(plain, run)
    arts, _ = execute(plain, ("metrics",))
    feats = _features(run)
    assert set(feats) == {"gps", "imu", "imu_gps", "imu_gps.causal", "ground_truth"}
    # the fixes in the level frame (the devkit's Mercator, what the models use), mapped back
    origin = arts["dataset"].gps.lla_deg_deg_m[0]
    gps = np.asarray(feats["gps"]["geometry"]["coordinates"])[:, [1, 0, 2]]
    np.testing.assert_allclose(lla_to_level_m(gps, origin), arts["gps"].fixes.p_enu_m,
                               rtol=0, atol=2e-4)  # 0.1 mm: the files' decimals
    oxts = arts["dataset"].gps.lla_deg_deg_m[12:]
    gt = np.asarray(feats["ground_truth"]["geometry"]["coordinates"])
    np.testing.assert_allclose(gt[:, [1, 0]], oxts[:, :2], rtol=0, atol=ATOL_DEG)
    np.testing.assert_allclose(gt[:, 2], oxts[:, 2], rtol=0, atol=1e-4)
    _same_in_kml(run)
