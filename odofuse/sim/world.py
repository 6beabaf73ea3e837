"""The synthetic world as data: the ground's height field, the boxes standing on it and
their band-limited textures (pure numpy; :mod:`odofuse.sim.render` draws it).

The world is a ground plane ``z = ground_z_m`` (or, with a :class:`Terrain`, the smooth
height field ``z = G(x, y)``: hills of a few hundred metres' wavelength) plus solid boxes
standing on it (buildings, parked cars, poles), each rotated about ``z``. Textures are
periodic, with a mip pyramid of 2x2 box-filtered levels for the renderer's trilinear
lookup.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["TexturePyramid", "Terrain", "BoxWorld", "make_pyramid", "fractal_texture"]


@dataclass(frozen=True)
class Terrain:
    """Ground height ``G(x, y) = z0_m + sum_i amp_m[i] cos(k[i] . (x, y) + phase_rad[i])``.

    Attributes
    ----------
    z0_m : offset (m). k_radpm : (M, 2) wave vectors (rad/m). amp_m, phase_rad : (M,).

    Its slope is at most ``sum_i amp_m[i] |k[i]|`` everywhere. Methods keep the dtype of
    their inputs (float32 in the renderer, float64 for the trajectory).
    """

    z0_m: float
    k_radpm: np.ndarray
    amp_m: np.ndarray
    phase_rad: np.ndarray

    def _phases(self, x: np.ndarray, y: np.ndarray):  # noqa: ANN202 - generator of arrays
        dt = np.result_type(x, y)
        for (kx, ky), a, ph in zip(self.k_radpm, self.amp_m, self.phase_rad):
            yield dt.type(kx) * x + dt.type(ky) * y + dt.type(ph), dt.type(a), kx, ky

    def height(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """``G`` (m) at world ``x``, ``y`` (m), any shape."""
        x, y = np.asarray(x), np.asarray(y)
        z = np.full(np.broadcast(x, y).shape, self.z0_m, dtype=np.result_type(x, y, np.float32))
        for arg, a, _, _ in self._phases(x, y):
            z += a * np.cos(arg)
        return z

    def height_grad(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, ...]:
        """``(G, dG/dx, dG/dy)`` at ``x``, ``y``."""
        x, y = np.asarray(x), np.asarray(y)
        dt = np.result_type(x, y, np.float32)
        z = np.full(np.broadcast(x, y).shape, self.z0_m, dtype=dt)
        gx, gy = np.zeros_like(z), np.zeros_like(z)
        for arg, a, kx, ky in self._phases(x, y):
            z += a * np.cos(arg)
            s = a * np.sin(arg)
            gx -= dt.type(kx) * s
            gy -= dt.type(ky) * s
        return z, gx, gy

    def hessian(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, ...]:
        """``(d2G/dx2, d2G/dxdy, d2G/dy2)`` at ``x``, ``y``."""
        x, y = np.asarray(x, float), np.asarray(y, float)
        hxx, hxy, hyy = (np.zeros(np.broadcast(x, y).shape) for _ in range(3))
        for arg, a, kx, ky in self._phases(x, y):
            c = a * np.cos(arg)
            hxx -= kx * kx * c
            hxy -= kx * ky * c
            hyy -= ky * ky * c
        return hxx, hxy, hyy


@dataclass(frozen=True)
class TexturePyramid:
    """Periodic texture and its 2x2 box-filtered mip levels.

    Attributes
    ----------
    levels : float32 (S / 2**l, S / 2**l) arrays, level 0 finest, values ~[0, 1].
    texel_m : size of a level-0 texel on the surface (m).
    """

    levels: tuple[np.ndarray, ...]
    texel_m: float


@dataclass(frozen=True)
class BoxWorld:
    """Ground plane and boxes standing on it (world frame: z up).

    Attributes
    ----------
    ground_z_m : height of the ground plane.
    center_xy_m : (M, 2) box centres. yaw_rad : (M,) rotation about z.
    half_xy_m : (M, 2) half length (local x) and half width (local y). height_m : (M,).
    tex_offset_m : (M, 2) offset of the box's texture coordinates.
    albedo : (M,) brightness factor of each box.
    ground, facade : texture pyramids. sun_dir : (3,) unit direction towards the light.
    terrain : the ground's height field, or None for the plane ``z = ground_z_m``.
    base_z_m : (M,) height of each box's bottom (with a terrain), or None (``ground_z_m``).
    """

    ground_z_m: float
    center_xy_m: np.ndarray
    yaw_rad: np.ndarray
    half_xy_m: np.ndarray
    height_m: np.ndarray
    tex_offset_m: np.ndarray
    albedo: np.ndarray
    ground: TexturePyramid
    facade: TexturePyramid
    sun_dir: np.ndarray
    terrain: Terrain | None = None
    base_z_m: np.ndarray | None = None


def make_pyramid(tex: np.ndarray, texel_m: float, n_levels: int = 8) -> TexturePyramid:
    """Mip pyramid of a periodic square texture with power-of-two size (2x2 means)."""
    levels = [np.ascontiguousarray(tex, dtype=np.float32)]
    while len(levels) < n_levels and levels[-1].shape[0] >= 8:
        a = levels[-1]
        s = a.shape[0] // 2
        levels.append(np.ascontiguousarray(a.reshape(s, 2, s, 2).mean(axis=(1, 3))))
    return TexturePyramid(tuple(levels), float(texel_m))


def fractal_texture(size: int, rng: np.random.Generator, beta: float = 1.0,
                    min_period_px: float = 2.5) -> np.ndarray:
    """Periodic multi-scale noise: white noise shaped by ``|f|^-beta`` in the Fourier
    domain, no energy above ``1 / min_period_px``; zero mean, unit std, (size, size)."""
    import scipy.fft

    white = rng.standard_normal((size, size), dtype=np.float32)
    f = scipy.fft.rfft2(white)
    fy = np.fft.fftfreq(size).astype(np.float32)[:, None]
    fx = np.fft.rfftfreq(size).astype(np.float32)[None, :]
    fr = np.hypot(fx, fy)
    fr[0, 0] = 1.0
    gain = fr ** (-beta) * (fr < 1.0 / min_period_px)
    gain[0, 0] = 0.0
    out = scipy.fft.irfft2(f * gain, s=(size, size))
    return out / out.std()
