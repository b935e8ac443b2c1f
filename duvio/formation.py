"""The underwater image formation model of the ``turbid`` scenario, as plain tensor functions.

Turbid image formation (SPEC §5, Akkaynak & Treibitz): for a downward camera at altitude ``h``
lit by the vehicle's own light, a pixel at angle ``theta`` from the optical axis sees the seabed
at range ``d = h / cos(theta)``; the direct signal travels ``2 d`` (light out and back),

    I = [(1 - w) J + w PSF * J] * exp(-2 beta_D m d) + B_inf * (1 - exp(-beta_B m d)) * cos(theta)^k,

with ``m`` a fractal medium-density map, ``beta_D != beta_B``, the light cone ``cos^k`` shaping
the backscatter veil, and forward scattering: the share ``w = 1 - exp(-g beta_D m d)`` of the
direct signal spread by a wide point-spread function. Marine snow, lit by the vehicle's light, adds
to ``I``. The sensor then sees ``I`` dimmed by the light level ``L``, adds shot and read noise, and
its auto-gain restores the clean frame's mean brightness, so the noise grows as light and
transmission fall:

    out = g (L I + n),  n ~ N(0, (r + s sqrt(L I))^2),  g = clip(mean(J) / mean(L I), 1, g_max).

The random draws of its parameters live in :class:`duvio.scenarios.RandomUnderwaterTurbidity`.
"""

from __future__ import annotations

import math

import torch
import torch.nn.functional as F
from torch import Tensor

NOMINAL_HALF_FIELD = (320.0 / 413.3, 256.0 / 413.7)
"""Half image width and height in focal lengths (harbor camera): angles off the optical axis."""


def off_axis_angle(height: int, width: int, device: torch.device | str = "cpu") -> Tensor:
    """(H, W) angle in radians between each pixel's ray and the optical axis (equidistant model)."""
    y = torch.linspace(-1.0, 1.0, height, device=device)[:, None] * NOMINAL_HALF_FIELD[1]
    x = torch.linspace(-1.0, 1.0, width, device=device)[None, :] * NOMINAL_HALF_FIELD[0]
    return torch.sqrt(x**2 + y**2)


def _separable_filter(image: Tensor, kernel: Tensor) -> Tensor:
    """Filters (N, C, H, W) with per-image 1-D kernels (N, K) along both axes, reflect-padded.

    Laid out as one image with N * C channels and a grouped convolution, which oneDNN runs several
    times faster on CPU than a batch of single-channel images.
    """
    n, c, h, w = image.shape
    radius = kernel.shape[1] // 2
    taps = kernel.repeat_interleave(c, dim=0)
    x = F.pad(image.reshape(1, n * c, h, w), (radius, radius, 0, 0), mode="reflect")
    x = F.conv2d(x, taps.view(n * c, 1, 1, -1), groups=n * c)
    x = F.pad(x, (0, 0, radius, radius), mode="reflect")
    return F.conv2d(x, taps.view(n * c, 1, -1, 1), groups=n * c).view(n, c, h, w)


def gaussian_blur(image: Tensor, sigma: Tensor | float) -> Tensor:
    """Gaussian blur of (N, C, H, W) with one sigma (pixels) per image, or one for all."""
    n = image.shape[0]
    sigma = torch.as_tensor(sigma, device=image.device, dtype=image.dtype).clamp(min=1e-3).expand(n)
    radius = max(1, math.ceil(3 * float(sigma.max())))
    taps = torch.arange(-radius, radius + 1, device=image.device, dtype=image.dtype)
    kernel = torch.exp(-0.5 * (taps[None] / sigma[:, None]) ** 2)
    return _separable_filter(image, kernel / kernel.sum(dim=1, keepdim=True))


def medium_maps(
    altitude_m: Tensor,
    beta_direct: Tensor,
    beta_backscatter: Tensor,
    veil: Tensor,
    density: Tensor,
    beam_exponent: float = 1.0,
) -> tuple[Tensor, Tensor]:
    """Transmission of the direct signal and backscatter of a medium, per pixel.

    Args:
        altitude_m: (N,) camera altitude above the seabed.
        beta_direct: (N,) attenuation of the direct signal, 1/m.
        beta_backscatter: (N,) backscatter coefficient, 1/m.
        veil: (N,) backscatter at infinite range (water brightness under the vehicle light).
        density: (N, 1, H, W) relative medium density (1 = uniform).
        beam_exponent: the light cone ``cos(theta)^k`` of the veil.

    Returns:
        (N, 1, H, W) transmission and (N, 1, H, W) backscatter.
    """
    n, _, h, w = density.shape
    cos_theta = torch.cos(off_axis_angle(h, w, density.device)).to(density.dtype)[None, None]
    optical_depth = density * altitude_m.view(n, 1, 1, 1) / cos_theta
    transmission = torch.exp(-2.0 * beta_direct.view(n, 1, 1, 1) * optical_depth)
    backscatter = veil.view(n, 1, 1, 1) * (1 - torch.exp(-beta_backscatter.view(n, 1, 1, 1) * optical_depth))
    return transmission, backscatter * cos_theta**beam_exponent


def forward_scatter(image: Tensor, transmission: Tensor, g: Tensor, psf_sigma_px: Tensor) -> Tensor:
    """The direct signal mixed with a wide-PSF blur of itself: ``(1 - w) J + w PSF * J``.

    The share spread is ``w = 1 - exp(-g beta_D m d)``, which is ``1 - transmission ** (g / 2)``
    since the direct signal's transmission is ``exp(-2 beta_D m d)``.

    Shape:
        (N, C, H, W) images, (N, 1, H, W) transmission, (N,) ``g`` and ``psf_sigma_px`` -> (N, C, H, W).
    """
    weight = 1.0 - transmission ** (g.view(-1, 1, 1, 1) / 2.0)
    return image + weight * (gaussian_blur(image, psf_sigma_px) - image)


def turbid_medium(image: Tensor, transmission: Tensor, backscatter: Tensor, g: Tensor, psf_sigma_px: Tensor) -> Tensor:
    """Applies a medium (:func:`medium_maps`) to (N, C, H, W) clean images in [0, 1].

    Args:
        image: (N, C, H, W) clean images.
        transmission: (N, 1, H, W) transmission of the direct signal.
        backscatter: (N, 1, H, W) backscatter.
        g: (N,) forward-scattering share (:func:`forward_scatter`).
        psf_sigma_px: (N,) the wide PSF's sigma, pixels.

    Returns:
        (N, C, H, W) turbid images in [0, 1].
    """
    return (forward_scatter(image, transmission, g, psf_sigma_px) * transmission + backscatter).clamp(0.0, 1.0)


def auto_gain_sensor(
    radiance: Tensor, light: Tensor, target_mean: Tensor, read_std: float, shot_std: float, max_gain: float, noise: Tensor
) -> Tensor:
    """A camera in low light: the dimmed radiance plus shot and read noise, then the auto-gain.

    The gain restores ``target_mean`` (the clean frame's mean brightness), within ``[1, max_gain]``.

    Args:
        radiance: (N, C, H, W) the scene in [0, 1] under full light.
        light: (N,) light level in (0, 1].
        target_mean: (N,) the mean brightness the gain aims for.
        read_std: noise at black, before the gain.
        shot_std: noise growth with the square root of the signal, before the gain.
        max_gain: the largest gain.
        noise: (N, C, H, W) standard normal draws.

    Returns:
        (N, C, H, W) frames in [0, 1].
    """
    signal = radiance * light.view(-1, 1, 1, 1)
    raw = signal + (read_std + shot_std * signal.clamp(min=0.0).sqrt()) * noise
    gain = (target_mean / signal.mean(dim=(1, 2, 3)).clamp(min=1e-6)).clamp(1.0, max_gain)
    return (gain.view(-1, 1, 1, 1) * raw).clamp(0.0, 1.0)


def drifting_density(coarse: Tensor, offset: Tensor, height: int, width: int) -> Tensor:
    """A coarse density map upsampled to each frame, shifted by that frame's drift (reflected at the borders).

    Shape:
        (N, 1, h, w) maps and (N, T, 2) shifts (x, y, in units of the image size) -> (N * T, 1, H, W).
    """
    n, frames = offset.shape[:2]
    y, x = torch.meshgrid(
        torch.linspace(-1.0, 1.0, height, device=coarse.device, dtype=coarse.dtype),
        torch.linspace(-1.0, 1.0, width, device=coarse.device, dtype=coarse.dtype),
        indexing="ij",
    )
    grid = torch.stack([x, y], dim=-1)[None] + 2.0 * offset.reshape(n * frames, 1, 1, 2)
    maps = coarse.repeat_interleave(frames, dim=0)
    return F.grid_sample(maps, grid, mode="bilinear", padding_mode="reflection", align_corners=True)
