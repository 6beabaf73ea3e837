"""The synthetic street or highway: boxes placed along the drive's path, and their textures
(pure numpy, no I/O)."""

from __future__ import annotations

import numpy as np

from odofuse.sim.world import BoxWorld, Terrain, fractal_texture, make_pyramid

__all__ = ["build_world", "street_textures"]

_ROAD_HALF_M = {"street": 6.0, "highway": 12.0}
"""Half the width kept clear of boxes around the path (m), by road."""
_SPECS = {  # length, depth, height ranges (m), lateral offset of the near face, gap, margin
    "building": ((8, 20), (6, 14), (6, 22), (0.5, 3.0), (1, 6), 3.0),
    "car": ((4, 4.6), (1.7, 1.9), (1.4, 1.6), (-1.9, -1.6), (6, 30), 2.0),
    "pole": ((0.25, 0.3), (0.25, 0.3), (4, 6), (-0.5, -0.3), (12, 35), 2.0),
    "rail": ((20, 60), (0.25, 0.3), (0.7, 0.8), (0.3, 0.6), (2, 30), 1.0),
    "lamp": ((0.2, 0.25), (0.2, 0.25), (8, 11), (0.8, 1.5), (35, 60), 1.0),
    "house": ((8, 18), (7, 12), (5, 12), (13, 78), (40, 160), 12.0),
}
_KINDS = {"street": ("building", "car", "pole"), "highway": ("rail", "lamp", "house")}


def _path_by_arc(p_xy: np.ndarray, before_m: float, after_m: float) -> tuple[np.ndarray, ...]:
    """Path resampled every metre, extended straight before its start and after its end.

    Returns ``(xy (K, 2), heading (K,))``.
    """
    seg = np.linalg.norm(np.diff(p_xy, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    keep = np.concatenate([[True], seg > 1e-9])
    s, p = s[keep], p_xy[keep]
    if len(s) < 2:  # never moved: a straight street along x
        s, p = np.array([0.0, 1.0]), np.array([p_xy[0], p_xy[0] + [1.0, 0.0]])
    grid = np.arange(-before_m, s[-1] + after_m, 1.0)
    x, y = np.interp(grid, s, p[:, 0]), np.interp(grid, s, p[:, 1])
    h0 = np.arctan2(*(p[1] - p[0])[::-1])
    h1 = np.arctan2(*(p[-1] - p[-2])[::-1])
    lo, hi = grid < 0, grid > s[-1]
    x[lo], y[lo] = p[0, 0] + grid[lo] * np.cos(h0), p[0, 1] + grid[lo] * np.sin(h0)
    x[hi] = p[-1, 0] + (grid[hi] - s[-1]) * np.cos(h1)
    y[hi] = p[-1, 1] + (grid[hi] - s[-1]) * np.sin(h1)
    xy = np.stack([x, y], axis=1)
    d = np.gradient(xy, axis=0)
    return xy, np.arctan2(d[:, 1], d[:, 0])


def _clear(path_xy: np.ndarray, c: np.ndarray, yaw: float, half: np.ndarray,
           margin_m: float) -> bool:
    """True when no path point lies within ``margin_m`` of the box footprint."""
    e = path_xy - c
    cy, sy = np.cos(yaw), np.sin(yaw)
    lx, ly = cy * e[:, 0] + sy * e[:, 1], -sy * e[:, 0] + cy * e[:, 1]
    inside = (np.abs(lx) < half[0] + margin_m) & (np.abs(ly) < half[1] + margin_m)
    return not inside.any()


def _along(path_xy: np.ndarray, heading: np.ndarray, rng: np.random.Generator, kind: str,
           boxes: list[tuple], road_half_m: float) -> None:
    """Append boxes of one ``kind`` (:data:`_SPECS`) on both sides of the road, their near
    faces offset from its edge ``road_half_m`` off the path."""
    spec = _SPECS[kind]
    (l_lo, l_hi), (w_lo, w_hi), (h_lo, h_hi), (o_lo, o_hi), (g_lo, g_hi), margin = spec
    n = len(path_xy)
    for side in (-1.0, 1.0):
        s = rng.uniform(0, g_hi)
        while s < n - 1:
            length, depth = rng.uniform(l_lo, l_hi), rng.uniform(w_lo, w_hi)
            k = min(int(s + length / 2), n - 1)
            yaw = heading[k]
            off = road_half_m + rng.uniform(o_lo, o_hi) + depth / 2
            normal = np.array([-np.sin(yaw), np.cos(yaw)])
            c = path_xy[k] + side * off * normal
            half = np.array([length / 2, depth / 2])
            height = rng.uniform(h_lo, h_hi)
            if _clear(path_xy, c, yaw, half, margin):
                boxes.append((c, yaw, half, height))
            s += length + rng.uniform(g_lo, g_hi)


def _far(path_xy: np.ndarray, rng: np.random.Generator, n: int, boxes: list[tuple]) -> None:
    """Large distant blocks scattered 40-200 m around the path."""
    lo, hi = path_xy.min(axis=0) - 200.0, path_xy.max(axis=0) + 200.0
    tries = 0
    while n > 0 and tries < 50 * n:
        tries += 1
        c = rng.uniform(lo, hi)
        dist = np.min(np.linalg.norm(path_xy - c, axis=1))
        half = rng.uniform([10, 10], [30, 30])
        yaw = rng.uniform(-np.pi, np.pi)
        if dist > 40.0 and dist < 200.0 and _clear(path_xy, c, yaw, half, 12.0):
            boxes.append((c, yaw, half, rng.uniform(15, 45)))
            n -= 1


def street_textures(rng: np.random.Generator, size_px: int) -> tuple[np.ndarray, np.ndarray]:
    """Periodic ground and facade textures (values ~0..1), non-periodic content inside.

    Ground: pink noise (asphalt-like) with light and dark patches. Facade: pink noise with
    randomly placed and sized windows (framed dark rectangles), never on a regular grid.
    """
    ground = 0.45 + 0.11 * fractal_texture(size_px, rng, beta=1.0)
    facade = 0.52 + 0.12 * fractal_texture(size_px, rng, beta=0.9)
    s = size_px
    for _ in range(s * s // 6000):  # ground patches 3-30 texels
        w, h = rng.integers(3, 30, size=2)
        x, y = rng.integers(0, s - 30, size=2)
        ground[y:y + h, x:x + w] += rng.choice([-1.0, 1.0]) * rng.uniform(0.05, 0.18)
    for _ in range(s * s // 2800):  # windows 12-40 texels
        w, h = rng.integers(12, 40, size=2)
        x, y = rng.integers(2, s - 44, size=2)
        facade[y - 2:y + h + 2, x - 2:x + w + 2] = rng.uniform(0.7, 0.9)
        facade[y:y + h, x:x + w] = rng.uniform(0.08, 0.3) + 0.05 * facade[y:y + h, x:x + w]
    return np.clip(ground, 0.02, 0.98), np.clip(facade, 0.02, 0.98)


def _box_bases(terrain: Terrain, boxes: list[tuple]) -> np.ndarray:
    """(M,) bottom of each box on the terrain: the lowest ground under its centre and
    corners, 0.3 m lower still, so that no box floats above a slope."""
    out = np.empty(len(boxes))
    for i, (c, yaw, half, _) in enumerate(boxes):
        cy, sy = np.cos(yaw), np.sin(yaw)
        lx = np.array([0.0, 1, 1, -1, -1]) * half[0]
        ly = np.array([0.0, 1, -1, 1, -1]) * half[1]
        z = terrain.height(c[0] + cy * lx - sy * ly, c[1] + sy * lx + cy * ly)
        out[i] = float(z.min()) - 0.3
    return out


def build_world(p_xy_m: np.ndarray, ground_z_m: float, rng: np.random.Generator,
                texture_size_px: int, ground_texel_m: float = 0.03,
                facade_texel_m: float = 0.05, terrain: Terrain | None = None,
                road: str = "street") -> BoxWorld:
    """A road along the path ``p_xy_m`` (N, 2), large blocks far away. A ``"street"`` has
    buildings, parked cars and poles on both sides (never on the road: at least 6 m from
    the path); a ``"highway"`` guard rails and lamp posts at its edges (12 m from the path)
    and sparse houses 25-90 m off, so that most texture is far. With a ``terrain`` the
    ground is its height field and every box stands on it (``ground_z_m`` is then unused by
    the renderer)."""
    path_xy, heading = _path_by_arc(np.asarray(p_xy_m, dtype=float), 40.0, 150.0)
    boxes: list[tuple] = []
    for kind in _KINDS[road]:
        _along(path_xy, heading, rng, kind, boxes, _ROAD_HALF_M[road])
    _far(path_xy, rng, 25, boxes)
    ground, facade = street_textures(rng, texture_size_px)
    m = len(boxes)
    sun = np.array([0.5, 0.3, 0.81])
    return BoxWorld(
        ground_z_m=float(ground_z_m),
        center_xy_m=np.array([b[0] for b in boxes]).reshape(m, 2),
        yaw_rad=np.array([b[1] for b in boxes]),
        half_xy_m=np.array([b[2] for b in boxes]).reshape(m, 2),
        height_m=np.array([b[3] for b in boxes]),
        tex_offset_m=rng.uniform(0, 200, size=(m, 2)),
        albedo=rng.uniform(0.7, 1.15, size=m),
        ground=make_pyramid(ground, ground_texel_m),
        facade=make_pyramid(facade, facade_texel_m),
        sun_dir=sun / np.linalg.norm(sun),
        terrain=terrain,
        base_z_m=None if terrain is None else _box_bases(terrain, boxes),
    )
