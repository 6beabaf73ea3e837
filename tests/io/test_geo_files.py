"""GeoJSON (RFC 7946) and KML track files: structure, round trips, one test per malformed case."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from odofuse.errors import DataFormatError, OdofuseError
from odofuse.io.geo_files import (
    GeoTrack,
    geo_track,
    geojson_text,
    kml_text,
    read_geojson,
    read_kml,
)


def _lla(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([49.01 + np.cumsum(rng.uniform(0, 1e-5, n)),
                            8.43 + np.cumsum(rng.uniform(0, 1e-5, n)),
                            112.0 + rng.normal(0, 1, n)])


def _tracks() -> list[GeoTrack]:
    a, b = _lla(30, 1), _lla(20, 2)
    return [GeoTrack("vision_imu", (a,)), GeoTrack("gps", (b[:8], b[11:]))]


def test_geojson_is_rfc7946_lon_lat_one_feature_per_track(tmp_path: Path) -> None:
    doc = json.loads(geojson_text(_tracks()))
    assert doc["type"] == "FeatureCollection"
    feats = doc["features"]
    assert [f["type"] for f in feats] == ["Feature", "Feature"]
    assert [f["properties"]["name"] for f in feats] == ["vision_imu", "gps"]
    one, two = (f["geometry"] for f in feats)
    assert one["type"] == "LineString" and len(one["coordinates"]) == 30
    lon, lat, alt = one["coordinates"][0]  # [longitude, latitude, altitude]
    assert 8.4 < lon < 8.5 and 49.0 < lat < 49.1 and 100 < alt < 125
    assert two["type"] == "MultiLineString"  # a track with a gap is not drawn across it
    assert [len(line) for line in two["coordinates"]] == [8, 9]
    assert feats[1]["properties"]["n_positions"] == 17


@pytest.mark.parametrize(("write", "read", "name"), [
    (lambda t: geojson_text(t), read_geojson, "t.geojson"),
    (lambda t: kml_text(t, "a & <b>"), read_kml, "t.kml"),
])
def test_round_trip(tmp_path: Path, write, read, name: str) -> None:
    tracks = _tracks()
    (tmp_path / name).write_text(write(tracks))
    back = read(tmp_path / name)
    assert [t.name for t in back] == [t.name for t in tracks]
    for got, want in zip(back, tracks):
        assert len(got.parts) == len(want.parts)
        for g, w in zip(got.parts, want.parts):
            np.testing.assert_allclose(g[:, :2], w[:, :2], rtol=0, atol=5e-10)  # 0.1 mm
            np.testing.assert_allclose(g[:, 2], w[:, 2], rtol=0, atol=5e-5)


def test_kml_is_kml22_with_one_placemark_per_track(tmp_path: Path) -> None:
    import xml.etree.ElementTree as ET

    root = ET.fromstring(kml_text(_tracks(), "drive"))
    q = "{http://www.opengis.net/kml/2.2}"
    assert root.tag == q + "kml" and root.findtext(f"{q}Document/{q}name") == "drive"
    marks = root.findall(f"{q}Document/{q}Placemark")
    assert [m.findtext(q + "name") for m in marks] == ["vision_imu", "gps"]
    first = marks[0].find(f"{q}LineString/{q}coordinates").text.split()[0]
    lon, lat, _ = (float(v) for v in first.split(","))
    assert 8.4 < lon < 8.5 and 49.0 < lat < 49.1
    assert len(marks[1].findall(f"{q}MultiGeometry/{q}LineString")) == 2


def test_geo_track_cuts_at_gaps_and_drops_lone_positions() -> None:
    t = np.r_[np.arange(10) * 0.1, 1.5, np.arange(30, 40) * 0.1]  # a lone fix between gaps
    tr = geo_track("gps", t, _lla(len(t)))
    assert tr is not None and [len(p) for p in tr.parts] == [10, 10]
    assert geo_track("x", np.array([0.0]), _lla(1)) is None
    assert geo_track("x", np.array([0.0, 5.0, 10.0]), _lla(3)) is not None  # even steps
    with pytest.raises(OdofuseError, match="3 times but 2"):
        geo_track("x", np.arange(3.0), _lla(2))


@pytest.mark.parametrize(("parts", "match"), [
    ((), "no part"),
    ((np.zeros((1, 3)),), r"must be \(N >= 2, 3\)"),
    ((np.full((3, 3), np.nan),), "NaN"),
    ((np.array([[91.0, 8.0, 0.0], [49.0, 8.0, 0.0]]),), "latitude beyond"),
])
def test_geo_track_rejects_bad_positions(parts, match: str) -> None:
    with pytest.raises(OdofuseError, match=match):
        GeoTrack("x", parts)


_LINE = {"type": "LineString", "coordinates": [[8.4, 49.0, 1.0], [8.41, 49.01, 1.0]]}


@pytest.mark.parametrize(("text", "match"), [
    ('{"type": "FeatureCollection",\n "features": [', r"t\.geojson:2: not JSON"),
    ('{"type": "Feature", "geometry": null}', "not a GeoJSON FeatureCollection"),
    (json.dumps({"type": "FeatureCollection", "features": [{"type": "Feature"}]}),
     "feature 0: not a Feature with a geometry"),
    (json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "geometry": {"type": "Point", "coordinates": [8.4, 49.0]}}]}),
     "'Point' is not a LineString"),
    (json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "geometry": {**_LINE, "coordinates": [[8.4, 49.0]]}}]}),
     "two or more positions"),
    (json.dumps({"type": "FeatureCollection", "features": [
        {"type": "Feature", "geometry": {**_LINE, "coordinates": [[8.4, "49"], [8.4, 49]]}}]}),
     "line 0, position 0: expected"),
    (json.dumps({"type": "FeatureCollection", "features": [  # lat, lon swapped: lat 100
        {"type": "Feature", "geometry": {**_LINE, "coordinates": [[49.0, 100.0], [8, 9]]}}]}),
     r"position 0: \[49.0, 100.0\] is not \[longitude, latitude\]"),
])
def test_geojson_malformed_names_file_and_place(tmp_path: Path, text: str, match: str) -> None:
    (tmp_path / "t.geojson").write_text(text)
    with pytest.raises(DataFormatError, match=match):
        read_geojson(tmp_path / "t.geojson")


_KML = '<kml xmlns="http://www.opengis.net/kml/2.2"><Document>{}</Document></kml>'


@pytest.mark.parametrize(("text", "match"), [
    ("<kml><Document>", r"t\.kml:1: not XML"),
    ("<gpx></gpx>", "is not KML 2.2"),
    (_KML.format("<Placemark><name>a</name></Placemark>"), r"Placemark 0 \(a\): no LineString"),
    (_KML.format("<Placemark><LineString><coordinates>8.4,49.0 8.4;49.1</coordinates>"
                 "</LineString></Placemark>"), "tuple 1: expected lon,lat"),
    (_KML.format("<Placemark><LineString><coordinates>8.4,49.0</coordinates>"
                 "</LineString></Placemark>"), "two or more positions"),
])
def test_kml_malformed_names_file_and_place(tmp_path: Path, text: str, match: str) -> None:
    (tmp_path / "t.kml").write_text(text)
    with pytest.raises(DataFormatError, match=match):
        read_kml(tmp_path / "t.kml")


def test_missing_files(tmp_path: Path) -> None:
    with pytest.raises(DataFormatError, match=r"no\.geojson: cannot read GeoJSON"):
        read_geojson(tmp_path / "no.geojson")
    with pytest.raises(DataFormatError, match=r"no\.kml: cannot read KML"):
        read_kml(tmp_path / "no.kml")
