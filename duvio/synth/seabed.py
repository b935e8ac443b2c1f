"""Procedural seabeds: periodic albedo tiles (the harbor look with sand ripples, rocks and clutter; a held-out rubble look)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import scipy.fft


@dataclass(frozen=True)
class Seabed:
    """A periodic albedo tile on the plane z = 0.

    Attributes:
        albedo: (N, N) float32 reflectance in [0, 1]; row = world y, column = world x.
        texel_m: side of one texel in metres.
    """

    albedo: np.ndarray
    texel_m: float


def fractal_noise(rng: np.random.Generator, size: int, beta: float) -> np.ndarray:
    """Periodic (size, size) noise with power spectrum ~ f^-beta, zero mean, unit std."""
    spectrum = scipy.fft.rfft2(rng.standard_normal((size, size), dtype=np.float32), workers=-1)
    fy = scipy.fft.fftfreq(size).astype(np.float32)[:, None]
    fx = scipy.fft.rfftfreq(size).astype(np.float32)[None, :]
    radius = fx**2 + fy**2
    radius[0, 0] = np.inf
    spectrum *= radius ** np.float32(-beta / 4)
    field = scipy.fft.irfft2(spectrum, s=(size, size), workers=-1)
    return (field - field.mean()) / field.std()


def _ripples(rng: np.random.Generator, size: int, texel_m: float) -> np.ndarray:
    wavelength_m = rng.uniform(0.08, 0.14)
    angle = rng.uniform(0, np.pi)
    cycles = size * texel_m / wavelength_m
    kx, ky = np.round(cycles * np.cos(angle)), np.round(cycles * np.sin(angle))
    y, x = np.mgrid[0:size, 0:size].astype(np.float32) / size
    warp = 2.5 * fractal_noise(rng, size, 3.5)
    patches = np.clip(0.5 + 0.8 * fractal_noise(rng, size, 3.0), 0, 1)
    return patches * np.sin(2 * np.pi * (kx * x + ky * y) + warp) * 0.004


def _stamp(canvas: np.ndarray, patch: np.ndarray, row: int, col: int, mask: np.ndarray, blend: str) -> None:
    """Writes ``patch`` into the periodic ``canvas`` at (row, col) where ``mask`` > 0."""
    rows = (np.arange(patch.shape[0]) + row) % canvas.shape[0]
    cols = (np.arange(patch.shape[1]) + col) % canvas.shape[1]
    region = canvas[np.ix_(rows, cols)]
    region = region + patch * mask if blend == "add" else region * (1 - mask) + patch * mask
    canvas[np.ix_(rows, cols)] = region


def _rocks(rng: np.random.Generator, albedo: np.ndarray, height: np.ndarray, texel_m: float, count: int) -> None:
    size = albedo.shape[0]
    for _ in range(count):
        radius = rng.uniform(0.04, 0.35) / texel_m
        half = int(np.ceil(radius * 1.6))
        y, x = np.mgrid[-half : half + 1, -half : half + 1].astype(np.float32)
        angle = np.arctan2(y, x)
        wobble = sum(rng.uniform(0.03, 0.12) * np.cos(k * angle + rng.uniform(0, 6.3)) for k in range(2, 6))
        stretch = rng.uniform(0.6, 1.0)
        rho = np.sqrt((x * stretch) ** 2 + y**2) / (radius * (1 + wobble))
        mask = np.clip((1.0 - rho) * 6.0, 0, 1)
        dome = np.sqrt(np.clip(1 - rho**2, 0, None)) * radius * texel_m * rng.uniform(0.3, 0.7)
        grain = rng.normal(0.0, 0.04, mask.shape).astype(np.float32)
        tone = rng.uniform(0.15, 0.6) + grain + 0.05 * np.cos(angle * 3)
        row, col = rng.integers(0, size, 2)
        _stamp(albedo, tone.astype(np.float32), row, col, mask, "over")
        _stamp(height, dome.astype(np.float32), row, col, mask, "add")


def _clutter(rng: np.random.Generator, albedo: np.ndarray, height: np.ndarray, texel_m: float, count: int) -> None:
    """Pipes, tyres, concrete blocks and ropes, drawn away from the tile border."""
    size = albedo.shape[0]
    margin = min(int(0.6 / texel_m), size // 4)
    for _ in range(count):
        kind = rng.integers(0, 4)
        tone = float(rng.choice([rng.uniform(0.05, 0.15), rng.uniform(0.65, 0.9)]))
        centre = rng.integers(margin, size - margin, 2)
        if kind == 0:  # pipe
            direction = rng.standard_normal(2)
            end = centre + (direction / np.linalg.norm(direction) * rng.uniform(0.5, 3.0) / texel_m).astype(int)
            end = np.clip(end, margin, size - margin)
            width = max(2, int(rng.uniform(0.05, 0.2) / texel_m))
            cv2.line(albedo, tuple(map(int, centre)), tuple(map(int, end)), tone, width)
            cv2.line(height, tuple(map(int, centre)), tuple(map(int, end)), width * texel_m * 0.5, width)
        elif kind == 1:  # tyre
            radius = int(rng.uniform(0.2, 0.4) / texel_m)
            cv2.circle(albedo, tuple(map(int, centre)), radius, 0.06, max(2, radius // 3))
            cv2.circle(height, tuple(map(int, centre)), radius, 0.08, max(2, radius // 3))
        elif kind == 2:  # concrete block
            half = (rng.uniform(0.15, 0.5, 2) / texel_m).astype(int)
            box = ((int(centre[0]), int(centre[1])), (int(2 * half[0]), int(2 * half[1])), float(rng.uniform(0, 180)))
            corners = cv2.boxPoints(box).astype(np.int32)
            cv2.fillConvexPoly(albedo, corners, tone)
            cv2.fillConvexPoly(height, corners, 0.15)
        else:  # rope: a wavy thin line
            steps = np.cumsum(rng.normal(0, 0.05 / texel_m, (40, 2)) + rng.normal(0, 0.05 / texel_m, 2), axis=0)
            points = np.clip(centre + steps, margin, size - margin).astype(np.int32)
            cv2.polylines(albedo, [points], False, tone, max(2, int(0.02 / texel_m)))


def _relief_shaded(albedo: np.ndarray, height: np.ndarray, texel_m: float, light: tuple[float, float, float]) -> np.ndarray:
    """Albedo times Lambertian shading of the height field under a distant ``light`` direction, slightly blurred."""
    grad_y, grad_x = np.gradient(height, texel_m)
    lx, ly, lz = np.array(light) / np.linalg.norm(light)
    shade = (lz - grad_x * lx - grad_y * ly) / np.sqrt(1 + grad_x**2 + grad_y**2) / lz
    return cv2.GaussianBlur(np.clip(albedo * np.clip(shade, 0.3, 1.6), 0.02, 1.0).astype(np.float32), (0, 0), 0.6)


def make_seabed(rng: np.random.Generator, size: int = 4096, texel_m: float = 0.004) -> Seabed:
    """Draws a harbor seabed tile: low-texture sand with ripples, rocks and clutter, relief-shaded.

    Args:
        rng: source of randomness (the same state gives the same tile).
        size: tile side in texels.
        texel_m: texel side in metres (the default tile is 16.4 m wide, periodic).
    """
    area_m2 = (size * texel_m) ** 2
    albedo = 0.42 + 0.07 * fractal_noise(rng, size, 2.2) + 0.03 * fractal_noise(rng, size, 0.8)
    height = _ripples(rng, size, texel_m) + 0.02 * fractal_noise(rng, size, 3.0)
    _rocks(rng, albedo, height, texel_m, count=int(0.6 * area_m2))
    _clutter(rng, albedo, height, texel_m, count=max(1, int(0.04 * area_m2)))
    return Seabed(albedo=_relief_shaded(albedo, height, texel_m, (0.45, 0.3, 1.0)), texel_m=texel_m)


def make_rubble_seabed(rng: np.random.Generator, size: int = 4096, texel_m: float = 0.004) -> Seabed:
    """Draws another look, held out from training: dark silt strewn with cobbles and weed, lit from another side.

    No ripples and no man-made clutter; a darker, rougher base, dense rocks, dark weed patches and a
    low light from the opposite quarter, so a model trained on :func:`make_seabed` has never seen it.

    Args:
        rng: source of randomness (the same state gives the same tile).
        size: tile side in texels.
        texel_m: texel side in metres.
    """
    area_m2 = (size * texel_m) ** 2
    albedo = 0.3 + 0.1 * fractal_noise(rng, size, 1.6)
    height = 0.03 * fractal_noise(rng, size, 2.6)
    _rocks(rng, albedo, height, texel_m, count=int(4 * area_m2))
    weed = np.clip(fractal_noise(rng, size, 3.2) - 0.8, 0, None)
    albedo = albedo * (1 - np.clip(2.5 * weed, 0, 0.7))
    return Seabed(albedo=_relief_shaded(albedo, height, texel_m, (-0.7, 0.6, 0.8)), texel_m=texel_m)


SEABEDS = {"harbor": make_seabed, "rubble": make_rubble_seabed}
"""Seabed looks by name: ``harbor`` (every preset's) and ``rubble`` (a held-out look for generalisation checks)."""
