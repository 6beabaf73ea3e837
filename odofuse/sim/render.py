"""Ray-cast renderer of the synthetic street (exact pinhole geometry, band-limited textures).

It draws a :class:`~odofuse.sim.world.BoxWorld`. For every pixel the ray of the rectified
pinhole camera is intersected with the ground and the boxes (slab test, boxes culled by
their projected bounding rectangle); the nearest hit is textured from a periodic texture
pyramid with trilinear mip-mapping chosen from the pixel footprint, which keeps distant
texture from aliasing. A ray meets the terrain where ``o_z + t d_z = G(o_xy + t d_xy)``:
Newton iterations from the hit of the tangent plane under the camera, kept inside the
bracket found so far (:func:`_terrain_hit`). Pixel ``(u, v)`` (0-based, centre at integer
coordinates, OpenCV's convention) shows the surface point ``X`` with ``K @ X_cam ~
(u, v, 1)``.
Shading is Lambertian (depends on the face normal only), so intensities do not change
with the viewpoint. This is the simulator's only OpenCV user (``cv2.remap`` samples the
textures).
"""

from __future__ import annotations

import cv2
import numpy as np

from odofuse.sim.world import BoxWorld, Terrain, TexturePyramid

__all__ = ["render_view"]

_NEAR_M = 0.05
_TERRAIN_MAX_M = 2000.0
_TERRAIN_ITERS = 6


def _remap_level(tex: np.ndarray, scale: float, u_m: np.ndarray, v_m: np.ndarray) -> np.ndarray:
    """Bilinear lookup of one mip level at surface coordinates (m), periodic."""
    s = tex.shape[0]
    mx = (u_m * np.float32(scale) - np.float32(0.5)).astype(np.float32, copy=False)
    my = (v_m * np.float32(scale) - np.float32(0.5)).astype(np.float32, copy=False)
    mx -= np.floor(mx / s) * s
    my -= np.floor(my / s) * s
    cols = 4096
    rows = -(-len(mx) // cols)
    pad = rows * cols - len(mx)
    mx = np.pad(mx, (0, pad)).reshape(rows, cols)
    my = np.pad(my, (0, pad)).reshape(rows, cols)
    val = cv2.remap(tex, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)
    return val.reshape(-1)[: len(u_m)]


def _sample(pyr: TexturePyramid, u_m: np.ndarray, v_m: np.ndarray, lod: np.ndarray) -> np.ndarray:
    """Trilinear texture lookup at flat surface coordinates (m) with mip level ``lod``."""
    n_lvl = len(pyr.levels)
    lod = np.clip(lod, 0.0, n_lvl - 1.0).astype(np.float32)
    lo = np.minimum(lod.astype(np.int8), max(n_lvl - 2, 0))
    frac = lod - lo
    out = np.empty(len(lod), np.float32)
    for lvl in range(n_lvl):
        sel = np.flatnonzero(lo == lvl)
        if not len(sel):
            continue
        u, v = u_m[sel], v_m[sel]
        sc = 1.0 / (pyr.texel_m * 2.0**lvl)
        v0 = _remap_level(pyr.levels[lvl], sc, u, v)
        if lvl + 1 < n_lvl:
            v1 = _remap_level(pyr.levels[lvl + 1], sc / 2, u, v)
            v0 += frac[sel] * (v1 - v0)
        out[sel] = v0
    return out


def _box_rects(world: BoxWorld, R_cw: np.ndarray, t_cw: np.ndarray, K: np.ndarray,
               size: tuple[int, int]) -> list[tuple[int, int, int, int, int]]:
    """Pixel rectangles ``(k, u0, u1, v0, v1)`` (exclusive ends) covering each visible box.

    All boxes at once: the 8 corners of every box in the camera, plus the points where the
    12 edges cross the near plane, projected; boxes wholly behind the near plane or off the
    image are left out.
    """
    c, s = np.cos(world.yaw_rad)[:, None], np.sin(world.yaw_rad)[:, None]
    hx, hy = world.half_xy_m[:, :1], world.half_xy_m[:, 1:]
    lx = np.array([-1.0, 1.0, 1.0, -1.0] * 2)[None, :] * hx
    ly = np.array([-1.0, -1.0, 1.0, 1.0] * 2)[None, :] * hy
    if world.base_z_m is None:
        z0 = world.ground_z_m
        zz = np.where(np.arange(8) < 4, z0, 0.0)[None, :] + \
            np.where(np.arange(8) < 4, 0.0, z0 + world.height_m[:, None])
    else:
        zb = world.base_z_m[:, None]
        zz = zb + np.where(np.arange(8) < 4, 0.0, world.height_m[:, None])
    X = np.stack([world.center_xy_m[:, :1] + c * lx - s * ly,
                  world.center_xy_m[:, 1:] + s * lx + c * ly, zz], axis=2)  # (M, 8, 3)
    P = X @ R_cw.T + t_cw
    edges = np.array([(0, 1), (1, 2), (2, 3), (3, 0), (4, 5), (5, 6), (6, 7), (7, 4),
                      (0, 4), (1, 5), (2, 6), (3, 7)])
    Pa, Pb = P[:, edges[:, 0]], P[:, edges[:, 1]]
    with np.errstate(divide="ignore", invalid="ignore"):
        lam = (_NEAR_M - Pa[..., 2]) / (Pb[..., 2] - Pa[..., 2])
    cross = (Pa[..., 2] > _NEAR_M) != (Pb[..., 2] > _NEAR_M)
    Q = np.concatenate([P, Pa + lam[..., None] * (Pb - Pa)], axis=1)  # (M, 20, 3)
    use = np.concatenate([P[..., 2] > _NEAR_M, cross], axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = Q[..., :2] / Q[..., 2:3] * [K[0, 0], K[1, 1]] + [K[0, 2], K[1, 2]]
    lo = np.where(use[..., None], uv, np.inf).min(axis=1)
    hi = np.where(use[..., None], uv, -np.inf).max(axis=1)
    w, h = size
    out = []
    for k in np.flatnonzero(use.any(axis=1)):
        u0, v0 = np.floor(lo[k]).astype(int)
        u1, v1 = np.ceil(hi[k]).astype(int) + 1
        u0, u1, v0, v1 = max(u0, 0), min(u1, w), max(v0, 0), min(v1, h)
        if u0 < u1 and v0 < v1:
            out.append((int(k), u0, u1, v0, v1))
    return out


def _hit_boxes(world: BoxWorld, o: np.ndarray, d: tuple[np.ndarray, ...],
               T_cam_world: np.ndarray, K: np.ndarray,
               size: tuple[int, int]) -> tuple[np.ndarray, ...]:
    """Nearest box hit per pixel: depth (inf = none), box id, face (0: x, 1: y, 2: top)."""
    w, h = size
    depth = np.full((h, w), np.inf, np.float32)
    box_id = np.full((h, w), -1, np.int32)
    face = np.zeros((h, w), np.int8)
    R_cw, t_cw = T_cam_world[:3, :3], T_cam_world[:3, 3]
    z0 = world.ground_z_m
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        inv_dz = np.float32(1.0) / d[2]
        for k, u0, u1, v0, v1 in _box_rects(world, R_cw, t_cw, K, size):
            dx, dy = (a[v0:v1, u0:u1] for a in d[:2])
            idz = inv_dz[v0:v1, u0:u1]
            c, s = np.float32(np.cos(world.yaw_rad[k])), np.float32(np.sin(world.yaw_rad[k]))
            ox, oy = (float(v) for v in o[:2] - world.center_xy_m[k])
            olx, oly = float(c * ox + s * oy), float(-s * ox + c * oy)
            dlx, dly = c * dx + s * dy, -s * dx + c * dy
            hx, hy = (float(v) for v in world.half_xy_m[k])
            zk = z0 if world.base_z_m is None else float(world.base_z_m[k])
            oz, top = float(zk - o[2]), float(zk + world.height_m[k] - o[2])
            ax, bx = (-hx - olx) / dlx, (hx - olx) / dlx
            ay, by = (-hy - oly) / dly, (hy - oly) / dly
            az, bz = np.float32(oz) * idz, np.float32(top) * idz
            nx, ny, nz = np.minimum(ax, bx), np.minimum(ay, by), np.minimum(az, bz)
            t_near = np.maximum(np.maximum(nx, ny), nz)
            t_far = np.minimum(np.minimum(np.maximum(ax, bx), np.maximum(ay, by)),
                               np.maximum(az, bz))
            best = depth[v0:v1, u0:u1]
            m = (t_near <= t_far) & (t_near > 0) & (t_near < best)
            if not m.any():
                continue
            best[m] = t_near[m]
            box_id[v0:v1, u0:u1][m] = k
            f = np.where(nx[m] >= ny[m], np.where(nx[m] >= nz[m], 0, 2),
                         np.where(ny[m] >= nz[m], 1, 2))
            face[v0:v1, u0:u1][m] = f
    return depth, box_id, face


def _shade_boxes(world: BoxWorld, o: np.ndarray, d: tuple[np.ndarray, ...], t: np.ndarray,
                 ids: np.ndarray, face: np.ndarray, fx: float) -> np.ndarray:
    """Intensities (0..1) of box hits given flat arrays of depth, id, face and ray dirs."""
    f32 = np.float32
    dx, dy, dz = d
    px, py, pz = (float(o[i]) + t * d[i] for i in range(3))
    c = np.cos(world.yaw_rad).astype(f32)[ids]
    s = np.sin(world.yaw_rad).astype(f32)[ids]
    ex = px - world.center_xy_m[:, 0].astype(f32)[ids]
    ey = py - world.center_xy_m[:, 1].astype(f32)[ids]
    lx, ly = c * ex + s * ey, s * -ex + c * ey
    is_x, is_top = face == 0, face == 2
    u = np.where(is_x, ly, lx) + world.tex_offset_m[:, 0].astype(f32)[ids] + f32(37.0) * face
    base = f32(world.ground_z_m) if world.base_z_m is None else world.base_z_m.astype(f32)[ids]
    v = np.where(is_top, ly, pz - base) + world.tex_offset_m[:, 1].astype(f32)[ids]
    ndl = np.abs(np.where(is_x, c * dx + s * dy, np.where(is_top, dz, c * dy - s * dx)))
    lod = np.log2(t / (f32(fx * world.facade.texel_m) * np.sqrt(np.maximum(ndl, f32(1e-6)))))
    # Lambertian shade per box face: 0 +x, 1 -x, 2 +y, 3 -y, 4 top
    yaw = world.yaw_rad[:, None] + np.array([0.0, np.pi, np.pi / 2, -np.pi / 2])
    lam = np.cos(yaw) * world.sun_dir[0] + np.sin(yaw) * world.sun_dir[1]
    lam = np.concatenate([lam, np.full((len(yaw), 1), world.sun_dir[2])], axis=1)
    table = ((0.55 + 0.45 * np.clip(lam, 0.0, 1.0)) * world.albedo[:, None]).astype(f32)
    side = np.where(is_x, lx < 0, ly < 0).astype(np.int8)
    fidx = np.where(is_top, 4, 2 * face + side)
    return table[ids, fidx] * _sample(world.facade, u, v, lod + f32(0.5))


def render_view(world: BoxWorld, T_world_cam: np.ndarray, K: np.ndarray,
                size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Render one rectified pinhole view.

    Parameters
    ----------
    world : the scene.
    T_world_cam : (4, 4) pose of the camera (x right, y down, z forward) in the world.
    K : (3, 3) intrinsics (px). size : (width, height) in pixels.

    Returns
    -------
    intensity : (H, W) float32, 0..1 (no sensor noise).
    depth_m : (H, W) float32 z of the hit point in the camera frame (inf for the sky).
    """
    w, h = size
    fx = float(K[0, 0])
    xn = ((np.arange(w, dtype=np.float64) - K[0, 2]) / K[0, 0]).astype(np.float32)[None, :]
    yn = ((np.arange(h, dtype=np.float64) - K[1, 2]) / K[1, 1]).astype(np.float32)[:, None]
    R = T_world_cam[:3, :3].astype(np.float32)
    o = T_world_cam[:3, 3]
    d = tuple(R[i, 0] * xn + R[i, 1] * yn + R[i, 2] for i in range(3))
    T_cam_world = np.linalg.inv(T_world_cam)
    depth, ids, face = _hit_boxes(world, o, d, T_cam_world, K, size)
    ndl_g = None
    if world.terrain is None:
        with np.errstate(divide="ignore", invalid="ignore"):
            t_g = np.where(d[2] < 0, float(world.ground_z_m - o[2]) / d[2], np.inf)
    else:
        t_g, ndl_g = _terrain_hit(world.terrain, o, d, depth)
    ground = t_g < depth
    depth = np.where(ground, t_g, depth)
    img = np.empty((h, w), np.float32)
    # sky: smooth gradient with elevation (no texture)
    elev = d[2] / np.sqrt(d[0] ** 2 + d[1] ** 2 + d[2] ** 2)
    img[:] = 0.62 + 0.3 * np.clip(elev, 0.0, 1.0)
    g = np.flatnonzero(ground)
    if len(g):
        tg = depth.reshape(-1)[g]
        gx = float(o[0]) + tg * d[0].reshape(-1)[g]
        gy = float(o[1]) + tg * d[1].reshape(-1)[g]
        ndl = np.abs(d[2].reshape(-1)[g]) if ndl_g is None else ndl_g.reshape(-1)[g]
        lod = np.log2(tg / (np.float32(fx * world.ground.texel_m) * np.sqrt(ndl)))
        img.reshape(-1)[g] = 0.85 * _sample(world.ground, gx, gy, lod + np.float32(0.5))
    b = np.flatnonzero(~ground & (ids >= 0))
    if len(b):
        db = tuple(a.reshape(-1)[b] for a in d)
        img.reshape(-1)[b] = _shade_boxes(world, o, db, depth.reshape(-1)[b],
                                          ids.reshape(-1)[b], face.reshape(-1)[b], fx)
    return img, depth


def _terrain_hit(terrain: Terrain, o: np.ndarray, d: tuple[np.ndarray, ...],
                 depth: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ray parameter of the first terrain hit per pixel (inf: none nearer than the box hit
    ``depth`` or ``_TERRAIN_MAX_M``) and ``|cos|`` of the ray with the surface normal.

    ``f(t) = o_z + t d_z - G(o_xy + t d_xy)`` is positive at the camera. A ray that rises
    faster than the terrain's largest slope never meets it; the others take Newton steps
    from the hit of the tangent plane under the camera, and a step that lands outside the
    bracket ``[lo, hi]`` (``f(lo) > 0 >= f(hi)``) is replaced by its midpoint (or, with no
    ``hi`` yet, by ``2 t + 1``). A pixel stops once ``|f| < 0.1 mm + 2e-7 t`` (float32), or
    when it is above the terrain at its cap; it is a hit where ``|f| < 1 mm + 2e-7 t`` with
    the ray going down through the surface (``f' < 0``) before the cap.
    """
    f32 = np.float32
    shape = d[0].shape
    dx, dy, dz = (np.ascontiguousarray(a, dtype=f32).reshape(-1) for a in d)
    ox, oy, oz = (float(v) for v in o)
    g0, gx0, gy0 = (float(v) for v in terrain.height_grad(np.float64(ox), np.float64(oy)))
    max_slope = float(np.sum(np.abs(terrain.amp_m) * np.linalg.norm(terrain.k_radpm, axis=1)))
    t_out = np.full(dx.shape, np.inf, f32)
    ndl_out = np.ones(dx.shape, f32)
    idx = np.flatnonzero(dz < f32(max_slope) * np.hypot(dx, dy))
    dx, dy, dz = dx[idx], dy[idx], dz[idx]
    t_cap = np.minimum(depth.reshape(-1)[idx], f32(_TERRAIN_MAX_M)).astype(f32)
    slope0 = dz - f32(gx0) * dx - f32(gy0) * dy
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(slope0 < 0, f32(oz - g0) / -slope0, t_cap).astype(f32)
    t = np.minimum(t, t_cap)
    lo, hi = np.zeros_like(t), np.full_like(t, np.inf)
    f, fp, gx, gy = (np.zeros_like(t) for _ in range(4))
    act = np.arange(len(t))
    for it in range(_TERRAIN_ITERS + 1):
        ta = t[act]
        G, gxa, gya = terrain.height_grad(f32(ox) + ta * dx[act], f32(oy) + ta * dy[act])
        fa = f32(oz) + ta * dz[act] - G
        fpa = dz[act] - gxa * dx[act] - gya * dy[act]
        f[act], fp[act], gx[act], gy[act] = fa, fpa, gxa, gya
        # done: converged, or above the terrain at the cap (no hit before the box/the limit)
        keep = (np.abs(fa) >= f32(1e-4) + f32(2e-7) * ta) & ~((ta >= t_cap[act]) & (fa > 0))
        if it == _TERRAIN_ITERS or not keep.any():
            break
        act, ta, fa, fpa = act[keep], ta[keep], fa[keep], fpa[keep]
        la = np.where(fa > 0, ta, lo[act])
        ha = np.where(fa <= 0, np.minimum(hi[act], ta), hi[act])
        lo[act], hi[act] = la, ha
        cap = t_cap[act]
        with np.errstate(divide="ignore", invalid="ignore"):
            t_new = ta - fa / fpa
        mid = np.where(np.isfinite(ha), f32(0.5) * (la + ha), np.minimum(f32(2) * ta + 1, cap))
        bad = ~np.isfinite(t_new) | (t_new <= la) | (t_new >= np.minimum(ha, cap * f32(1.001)))
        t[act] = np.minimum(np.where(bad, mid, t_new), cap)
    ok = (np.abs(f) < f32(1e-3) + f32(2e-7) * t) & (fp < 0) & (t < t_cap)
    t_out[idx] = np.where(ok, t, np.inf)
    ndl_out[idx] = np.abs(fp) / np.sqrt(f32(1) + gx * gx + gy * gy)
    return t_out.reshape(shape), ndl_out.reshape(shape)
