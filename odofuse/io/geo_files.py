"""Tracks on a map: GeoJSON (RFC 7946) and KML 2.2 files of WGS84 tracks.

A :class:`GeoTrack` is one named track in one or more parts (a track with a time gap, GPS
alone in an outage, is not drawn across the gap). GeoJSON: a ``FeatureCollection`` with one
``Feature`` per track, its geometry a ``LineString`` (``MultiLineString`` for a track in
parts), positions ``[longitude, latitude, altitude]`` (deg, deg, m), 9 decimals of a degree
(0.1 mm). KML: one ``Placemark`` per track with a ``LineString`` (a ``MultiGeometry`` of them
for a track in parts), ``lon,lat,alt`` tuples. Readers raise
:class:`~odofuse.errors.DataFormatError` naming the file and what is wrong.
"""

from __future__ import annotations

import json
import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from odofuse.core.frames import GeoReference, world_to_lla
from odofuse.core.types import Trajectory
from odofuse.errors import DataFormatError, OdofuseError

__all__ = ["GeoTrack", "geo_track", "geojson_text", "kml_text", "map_files", "read_geojson",
           "read_kml"]

KML_NS = "http://www.opengis.net/kml/2.2"
_DEG_DECIMALS = 9
_ALT_DECIMALS = 4


@dataclass(frozen=True)
class GeoTrack:
    """One named track in WGS84.

    Attributes
    ----------
    name : the track's name (the model).
    parts : one (N, 3) array per unbroken part: latitude, longitude (deg), altitude (m);
        N >= 2 (a line needs two positions), every value finite, latitudes in [-90, 90],
        longitudes in [-180, 180].
    """

    name: str
    parts: tuple[np.ndarray, ...]

    def __post_init__(self) -> None:
        if not self.parts:
            raise OdofuseError(f"GeoTrack {self.name!r}: no part")
        parts = []
        for k, part in enumerate(self.parts):
            a = np.asarray(part, dtype=float)
            if a.ndim != 2 or a.shape[1] != 3 or len(a) < 2:
                raise OdofuseError(f"GeoTrack {self.name!r}: part {k} must be (N >= 2, 3), "
                                   f"got {a.shape}")
            if not np.isfinite(a).all():
                raise OdofuseError(f"GeoTrack {self.name!r}: part {k} has NaN/inf")
            if np.abs(a[:, 0]).max() > 90.0 or np.abs(a[:, 1]).max() > 180.0:
                raise OdofuseError(f"GeoTrack {self.name!r}: part {k} has a latitude beyond "
                                   "+-90 or a longitude beyond +-180 deg")
            parts.append(a)
        object.__setattr__(self, "parts", tuple(parts))


def geo_track(name: str, t_s: np.ndarray, lla_deg_deg_m: np.ndarray,
              gap_factor: float = 1.5) -> GeoTrack | None:
    """A :class:`GeoTrack` from timed positions, cut where a time step exceeds
    ``gap_factor`` times the median step; parts of a single position are left out.

    Returns None when no part of two or more positions is left.
    """
    t = np.asarray(t_s, dtype=float)
    lla = np.asarray(lla_deg_deg_m, dtype=float)
    if len(t) != len(lla):
        raise OdofuseError(f"geo_track {name!r}: {len(t)} times but {len(lla)} positions")
    if len(t) < 2:
        return None
    dt = np.diff(t)
    cuts = np.flatnonzero(dt > gap_factor * float(np.median(dt))) + 1
    parts = tuple(p for p in np.split(lla, cuts) if len(p) >= 2)
    return GeoTrack(name, parts) if parts else None


def map_files(tracks: Mapping[str, Trajectory], geo: GeoReference,
              title: str = "odofuse tracks") -> dict[str, str]:
    """``tracks.geojson`` and ``tracks.kml``: every track (positions of its body) in WGS84.

    Parameters
    ----------
    tracks : name -> trajectory in the output frame ``geo`` places on the Earth.
    geo : see :func:`odofuse.core.frames.geo_reference`. title : the KML document's name.
    """
    geo_tracks = [g for name, traj in tracks.items()
                  if (g := geo_track(name, traj.t_s, world_to_lla(traj.p_world_m, geo)))]
    return {"tracks.geojson": geojson_text(geo_tracks), "tracks.kml": kml_text(geo_tracks, title)}


def _position(row: np.ndarray) -> list[float]:
    lat, lon, alt = (float(v) for v in row)
    return [round(lon, _DEG_DECIMALS), round(lat, _DEG_DECIMALS), round(alt, _ALT_DECIMALS)]


def geojson_text(tracks: Sequence[GeoTrack]) -> str:
    """The tracks as an RFC 7946 GeoJSON ``FeatureCollection`` (one Feature per track)."""
    features = []
    for tr in tracks:
        lines = [[_position(r) for r in part] for part in tr.parts]
        geometry = ({"type": "LineString", "coordinates": lines[0]} if len(lines) == 1
                    else {"type": "MultiLineString", "coordinates": lines})
        features.append({"type": "Feature",
                         "properties": {"name": tr.name,
                                        "n_positions": int(sum(len(p) for p in tr.parts))},
                         "geometry": geometry})
    return json.dumps({"type": "FeatureCollection", "features": features}) + "\n"


def _kml_coords(part: np.ndarray) -> str:
    return " ".join(",".join(repr(v) for v in _position(r)) for r in part)


def kml_text(tracks: Sequence[GeoTrack], title: str) -> str:
    """The tracks as a KML 2.2 document, one Placemark (a LineString) per track."""
    ET.register_namespace("", KML_NS)
    q = f"{{{KML_NS}}}"
    root = ET.Element(q + "kml")
    doc = ET.SubElement(root, q + "Document")
    ET.SubElement(doc, q + "name").text = title
    for tr in tracks:
        mark = ET.SubElement(doc, q + "Placemark")
        ET.SubElement(mark, q + "name").text = tr.name
        parent = mark if len(tr.parts) == 1 else ET.SubElement(mark, q + "MultiGeometry")
        for part in tr.parts:
            line = ET.SubElement(parent, q + "LineString")
            ET.SubElement(line, q + "tessellate").text = "1"
            ET.SubElement(line, q + "altitudeMode").text = "clampToGround"
            ET.SubElement(line, q + "coordinates").text = _kml_coords(part)
    ET.indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + ET.tostring(root, "unicode") + "\n"


def _read_text(path: Path, what: str) -> str:
    try:
        return Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFormatError(f"cannot read {what} file: {exc}", path) from exc


def _part_from_positions(coords: Any, path: Path, where: str) -> np.ndarray:
    if not isinstance(coords, list) or len(coords) < 2:
        raise DataFormatError(f"{where}: a line needs a list of two or more positions", path)
    rows = []
    for k, pos in enumerate(coords):
        ok = (isinstance(pos, list) and len(pos) in (2, 3)
              and all(isinstance(v, (int, float)) and not isinstance(v, bool)
                      and math.isfinite(v) for v in pos))
        if not ok:
            raise DataFormatError(f"{where}, position {k}: expected [lon, lat] or "
                                  f"[lon, lat, alt] numbers, got {pos!r}", path)
        lon, lat = float(pos[0]), float(pos[1])
        if abs(lon) > 180.0 or abs(lat) > 90.0:
            raise DataFormatError(f"{where}, position {k}: [{lon}, {lat}] is not "
                                  "[longitude, latitude] in degrees", path)
        rows.append([lat, lon, float(pos[2]) if len(pos) == 3 else 0.0])
    return np.asarray(rows)


def read_geojson(path: Path) -> list[GeoTrack]:
    """Read the tracks of a GeoJSON ``FeatureCollection`` of LineString/MultiLineString
    Features (as :func:`geojson_text` writes): lat, lon (deg), alt (m; 0 where absent)."""
    path = Path(path)
    try:
        doc = json.loads(_read_text(path, "GeoJSON"))
    except json.JSONDecodeError as exc:
        raise DataFormatError(f"not JSON: {exc.msg}", path, exc.lineno) from exc
    if not isinstance(doc, dict) or doc.get("type") != "FeatureCollection" or not isinstance(
            doc.get("features"), list):
        raise DataFormatError("not a GeoJSON FeatureCollection (type and features)", path)
    tracks = []
    for i, feat in enumerate(doc["features"]):
        where = f"feature {i}"
        geom = feat.get("geometry") if isinstance(feat, dict) else None
        if not isinstance(geom, dict) or feat.get("type") != "Feature":
            raise DataFormatError(f"{where}: not a Feature with a geometry", path)
        name = (feat.get("properties") or {}).get("name", f"track {i}")
        if geom.get("type") == "LineString":
            lines = [geom.get("coordinates")]
        elif geom.get("type") == "MultiLineString" and isinstance(geom.get("coordinates"), list):
            lines = geom["coordinates"]
        else:
            raise DataFormatError(f"{where}: geometry {geom.get('type')!r} is not a "
                                  "LineString or MultiLineString", path)
        parts = tuple(_part_from_positions(c, path, f"{where}, line {j}")
                      for j, c in enumerate(lines))
        if not parts:
            raise DataFormatError(f"{where}: a MultiLineString without lines", path)
        tracks.append(GeoTrack(str(name), parts))
    return tracks


def _kml_part(text: str | None, path: Path, where: str) -> np.ndarray:
    coords = []
    for k, tup in enumerate((text or "").split()):
        vals = tup.split(",")
        try:
            nums = [float(v) for v in vals]
        except ValueError:
            nums = []
        if len(nums) not in (2, 3) or not all(math.isfinite(v) for v in nums):
            raise DataFormatError(f"{where}, tuple {k}: expected lon,lat[,alt], got {tup!r}",
                                  path)
        coords.append(nums)
    return _part_from_positions(coords, path, where)


def read_kml(path: Path) -> list[GeoTrack]:
    """Read the Placemarks with LineStrings of a KML 2.2 file (as :func:`kml_text` writes)."""
    path = Path(path)
    text = _read_text(path, "KML")
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise DataFormatError(f"not XML: {exc}", path, exc.position[0]) from exc
    q = f"{{{KML_NS}}}"
    if root.tag != q + "kml":
        raise DataFormatError(f"root element {root.tag!r} is not KML 2.2 <kml>", path)
    tracks = []
    for i, mark in enumerate(root.iter(q + "Placemark")):
        name = mark.findtext(q + "name") or f"track {i}"
        lines = list(mark.iter(q + "LineString"))
        if not lines:
            raise DataFormatError(f"Placemark {i} ({name}): no LineString", path)
        parts = tuple(_kml_part(line.findtext(q + "coordinates"), path,
                                f"Placemark {i} ({name}), LineString {j}")
                      for j, line in enumerate(lines))
        tracks.append(GeoTrack(name, parts))
    return tracks
