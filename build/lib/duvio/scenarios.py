"""Underwater disturbances as kornia augmentations on (B, T, C, H, W) batches in [0, 1].

Three scenarios, as in the paper: ``original`` (unchanged), ``distortion`` (refraction-like elastic
warping with ripples, motion blur, sensor noise) and ``turbid`` (a scattering medium after the underwater image formation
model, marine snow, low-light noise). Each has a ``severity`` in [0, 1] (0 = no effect); ``None``
takes :data:`DEFAULT_SEVERITY`, the condition used for the paper's experiments. Scenarios compose
with ``+`` (``"distortion+turbid"``).

Temporal consistency: within one window (the T axis) the medium and the warp are drawn once and
shared by its frames (kornia ``VideoSequential(same_on_frame=True)``); noise and marine snow are
drawn per frame. All draws come from torch's global generator, so ``torch.manual_seed(s)`` before a
call fixes the result on a given device.

Turbid image formation: :mod:`duvio.formation`.
"""

from __future__ import annotations

import math
from typing import Any

import kornia.augmentation as K
import torch
import torch.nn.functional as F
from kornia.augmentation import AugmentationBase2D, IntensityAugmentationBase2D
from kornia.contrib import diamond_square
from torch import Tensor, nn

from duvio.formation import medium_maps, turbid_medium

DEFAULT_SEVERITY = {"original": 0.0, "distortion": 0.5, "turbid": 0.5}
"""The paper's conditions (its amounts are not published; these give clearly degraded, still textured frames)."""

def _check_video(frames: Tensor) -> None:
    if frames.ndim != 5:
        raise ValueError(f"expected a (B, T, C, H, W) batch, got shape {tuple(frames.shape)}")
    if not frames.is_floating_point():
        raise TypeError(f"expected a float batch in [0, 1], got {frames.dtype}")


def _unique_rows(keys: Tensor) -> tuple[Tensor, Tensor, Tensor]:
    """Distinct rows of (N, D) ``keys``: (rows, index of each row's first occurrence, inverse map)."""
    unique, inverse = torch.unique(keys, dim=0, return_inverse=True)
    first = torch.full((len(unique),), len(keys), dtype=torch.long, device=keys.device)
    first.scatter_reduce_(0, inverse, torch.arange(len(keys), device=keys.device), reduce="amin")
    return unique, first, inverse


class RandomUnderwaterTurbidity(IntensityAugmentationBase2D):
    """A random scattering medium per image (per window inside :class:`Scenario`).

    Args:
        severity: 0 (clear water) to 1 (extreme turbidity).
        p: probability of applying the medium to an image.
    """

    PARAMETERS = ("altitude_m", "beta_direct", "beta_backscatter", "veil", "medium", "blur_sigma")

    def __init__(self, severity: float, p: float = 1.0) -> None:
        super().__init__(p=p, same_on_batch=False)
        self.severity = severity

    def generate_parameters(self, batch_shape: tuple[int, ...]) -> dict[str, Tensor]:
        n, s = batch_shape[0], self.severity
        beta = s * torch.empty(n).uniform_(0.35, 0.6)
        return {
            "altitude_m": torch.empty(n).uniform_(1.5, 2.5),
            "beta_direct": beta,
            "beta_backscatter": beta * torch.empty(n).uniform_(1.0, 1.6),
            "veil": torch.empty(n).uniform_(0.5, 0.85),
            "medium": diamond_square((n, 1, 17, 33), roughness=0.6),
            "blur_sigma": s * torch.empty(n).uniform_(0.5, 2.0),
        }

    def apply_transform(
        self, input: Tensor, params: dict[str, Tensor], flags: dict[str, Any], transform: Tensor | None = None
    ) -> Tensor:
        h, w = input.shape[-2:]
        to = {k: params[k].to(input.device, input.dtype) for k in self.PARAMETERS}
        # A window's frames share their medium: build the maps once per distinct draw.
        keys = torch.cat([to[k].flatten(1) if to[k].ndim > 1 else to[k][:, None] for k in self.PARAMETERS], dim=1)
        _, first, inverse = _unique_rows(keys)
        medium = F.interpolate(to["medium"][first], size=(h, w), mode="bilinear", align_corners=True)
        transmission, backscatter = medium_maps(
            to["altitude_m"][first], to["beta_direct"][first], to["beta_backscatter"][first], to["veil"][first],
            density=1.0 + 0.5 * (2.0 * medium - 1.0),
        )
        return turbid_medium(input, transmission[inverse], backscatter[inverse], to["blur_sigma"] * h / 256.0)


def refraction_field(coarse: Tensor, waves: Tensor, height: int, width: int) -> Tensor:
    """(N, 2, H, W) displacement in [-1, 1]: the coarse grid upsampled bicubically, plus ripples.

    Args:
        coarse: (N, 2, h, w) displacements in [-1, 1] on a coarse grid.
        waves: (N, K, 5) ripples: amplitude in [0, 1], wavelength (fraction of the image), direction,
            phase (radians) and the direction of displacement (radians).
        height: output height.
        width: output width.
    """
    y, x = torch.meshgrid(
        torch.linspace(-1.0, 1.0, height, device=coarse.device, dtype=coarse.dtype),
        torch.linspace(-1.0, 1.0, width, device=coarse.device, dtype=coarse.dtype),
        indexing="ij",
    )
    field = F.interpolate(coarse, size=(height, width), mode="bicubic", align_corners=True)
    amp, wavelength, direction, phase, push = (waves[..., i, None, None] for i in range(5))
    ripple = amp * torch.sin(math.pi * (x * torch.cos(direction) + y * torch.sin(direction)) / wavelength + phase)
    push = torch.stack([(ripple * torch.cos(push)).sum(1), (ripple * torch.sin(push)).sum(1)], dim=1)
    return field + push / waves.shape[1]


def refraction_warp(image: Tensor, coarse: Tensor, waves: Tensor, amplitude: float) -> Tensor:
    """Warps images by a smooth random field plus refraction ripples (reflection at the borders).

    The field is smooth, so it is computed once per distinct parameter set (a window's frames share
    one) at a quarter of the resolution and upsampled.

    Args:
        image: (N, C, H, W) images.
        coarse: (N, 2, h, w) see :func:`refraction_field`.
        waves: (N, K, 5) see :func:`refraction_field`.
        amplitude: largest displacement as a fraction of the image size (normalised units / 2).

    Returns:
        (N, C, H, W) warped images.
    """
    n, _, h, w = image.shape
    _, first, inverse = _unique_rows(torch.cat([coarse.flatten(1), waves.flatten(1)], dim=1))
    fields = refraction_field(coarse[first], waves[first], max(16, h // 4), max(16, w // 4))
    field = F.interpolate(fields, size=(h, w), mode="bilinear", align_corners=True)[inverse]
    y, x = torch.meshgrid(
        torch.linspace(-1.0, 1.0, h, device=image.device, dtype=image.dtype),
        torch.linspace(-1.0, 1.0, w, device=image.device, dtype=image.dtype),
        indexing="ij",
    )
    grid = torch.stack([x, y], dim=-1)[None] + 2.0 * amplitude * field.permute(0, 2, 3, 1)
    return F.grid_sample(image, grid, mode="bilinear", padding_mode="reflection", align_corners=True)


class RandomRefraction(AugmentationBase2D):
    """Refraction-like warping: a smooth random (elastic) field plus ripples, one draw per image.

    Cheaper than kornia's thin-plate spline and elastic transform on CPU (one small field per image,
    upsampled), and shared by a window's frames inside :class:`Scenario`.

    Args:
        severity: 0 (no warp) to 1 (displacements up to 4 % of the image size).
        ripples: number of ripple waves.
    """

    def __init__(self, severity: float, ripples: int = 3, p: float = 1.0) -> None:
        super().__init__(p=p, same_on_batch=False)
        self.severity = severity
        self.ripples = ripples

    def generate_parameters(self, batch_shape: tuple[int, ...]) -> dict[str, Tensor]:
        n, k = batch_shape[0], self.ripples
        waves = torch.stack(
            [
                torch.empty(n, k).uniform_(0.3, 1.0),
                torch.empty(n, k).uniform_(0.08, 0.3),
                torch.empty(n, k).uniform_(0.0, 2 * math.pi),
                torch.empty(n, k).uniform_(0.0, 2 * math.pi),
                torch.empty(n, k).uniform_(0.0, 2 * math.pi),
            ],
            dim=-1,
        )
        return {"coarse": torch.empty(n, 2, 5, 9).uniform_(-1.0, 1.0), "waves": waves}

    def apply_transform(
        self, input: Tensor, params: dict[str, Tensor], flags: dict[str, Any], transform: Tensor | None = None
    ) -> Tensor:
        coarse = params["coarse"].to(input.device, input.dtype)
        waves = params["waves"].to(input.device, input.dtype)
        return refraction_warp(input, coarse, waves, amplitude=0.04 * self.severity)


class RandomMarineSnow(IntensityAugmentationBase2D):
    """Bright, blurred particles near the camera, new in every frame.

    Args:
        severity: 0 (none) to 1 (a blizzard of particles).
        particles: particles per 512 x 256 frame at severity 1.
    """

    def __init__(self, severity: float, particles: int = 250, p: float = 1.0) -> None:
        super().__init__(p=p, same_on_batch=False)
        self.severity = severity
        self.particles = particles

    def generate_parameters(self, batch_shape: tuple[int, ...]) -> dict[str, Tensor]:
        n, _, h, w = batch_shape
        count = max(1, round(self.severity * self.particles * h * w / (512 * 256)))
        return {
            "position": torch.rand(n, count, 2),
            "brightness": torch.empty(n, count).uniform_(0.2, 0.8) * math.sqrt(self.severity),
            "large": torch.rand(n, count) < 0.2,
        }

    def apply_transform(
        self, input: Tensor, params: dict[str, Tensor], flags: dict[str, Any], transform: Tensor | None = None
    ) -> Tensor:
        n, _, h, w = input.shape
        position = params["position"].to(input.device, input.dtype) * input.new_tensor([w - 1, h - 1])
        brightness = params["brightness"].to(input.device, input.dtype)
        sigma = torch.where(params["large"].to(input.device), 3.0, 0.7).to(input.dtype) * h / 256.0
        snow = splat_gaussians(n, h, w, position, sigma, brightness)
        return 1.0 - (1.0 - input) * (1.0 - snow.clamp(0.0, 1.0))


def splat_gaussians(n: int, height: int, width: int, centre: Tensor, sigma: Tensor, peak: Tensor) -> Tensor:
    """Renders Gaussian blobs directly (no full-image blur).

    Args:
        n: images.
        height: image height.
        width: image width.
        centre: (N, P, 2) blob centres (x, y) in pixels.
        sigma: (N, P) blob widths in pixels.
        peak: (N, P) blob peak values.

    Returns:
        (N, 1, H, W) sum of the blobs.
    """
    radius = max(1, math.ceil(3 * float(sigma.max())))
    offsets = torch.arange(-radius, radius + 1, device=centre.device, dtype=centre.dtype)
    dy, dx = torch.meshgrid(offsets, offsets, indexing="ij")
    base = centre.round()
    px = base[..., 0, None] + dx.flatten()  # (N, P, K*K)
    py = base[..., 1, None] + dy.flatten()
    distance2 = (px - centre[..., 0, None]) ** 2 + (py - centre[..., 1, None]) ** 2
    weight = peak[..., None] * torch.exp(-0.5 * distance2 / sigma[..., None] ** 2)
    inside = (px >= 0) & (px < width) & (py >= 0) & (py < height)
    index = (py.clamp(0, height - 1) * width + px.clamp(0, width - 1)).long()
    canvas = torch.zeros(n, height * width, device=centre.device, dtype=centre.dtype)
    canvas.scatter_add_(1, index.flatten(1), (weight * inside).flatten(1))
    return canvas.view(n, 1, height, width)


class RandomSensorNoise(IntensityAugmentationBase2D):
    """Signal-dependent (shot + read) noise, new in every frame, drawn on the input's device.

    Args:
        read_std: noise at black.
        shot_std: noise growth with the square root of the signal.
    """

    def __init__(self, read_std: float, shot_std: float, p: float = 1.0) -> None:
        super().__init__(p=p, same_on_batch=False)
        self.read_std = read_std
        self.shot_std = shot_std

    def apply_transform(
        self, input: Tensor, params: dict[str, Tensor], flags: dict[str, Any], transform: Tensor | None = None
    ) -> Tensor:
        std = self.read_std + self.shot_std * input.clamp(min=0.0).sqrt()
        return (input + std * torch.randn_like(input)).clamp(0.0, 1.0)


class Scenario(nn.Module):
    """A disturbance on (B, T, C, H, W) batches: per-window draws, then per-frame draws.

    Args:
        name: the scenario's name.
        severity: in [0, 1]; 0 returns the input unchanged.
        per_window: augmentations whose parameters are shared by a window's frames.
        per_frame: augmentations drawn anew for every frame.
    """

    def __init__(self, name: str, severity: float, per_window: list[nn.Module], per_frame: list[nn.Module]) -> None:
        super().__init__()
        self.name = name
        self.severity = severity
        self.per_window = K.VideoSequential(*per_window, data_format="BTCHW", same_on_frame=True) if per_window else None
        self.per_frame = nn.Sequential(*per_frame)

    def forward(self, frames: Tensor) -> Tensor:
        """(B, T, C, H, W) in [0, 1] -> the same shape, dtype and device."""
        _check_video(frames)
        if self.severity == 0.0:
            return frames
        x = frames.float()
        if self.per_window is not None:
            x = self.per_window(x)
        x = self.per_frame(x.flatten(0, 1)).view(frames.shape)
        return x.clamp(0.0, 1.0).to(frames.dtype)

    def extra_repr(self) -> str:
        return f"name={self.name!r}, severity={self.severity}"


def _original(severity: float) -> Scenario:
    return Scenario("original", 0.0, [], [])


def _distortion(severity: float) -> Scenario:
    s = severity
    blur = 2 * round(1 + 3 * s) + 1
    return Scenario(
        "distortion",
        s,
        per_window=[
            RandomRefraction(s),
            K.RandomMotionBlur(kernel_size=blur, angle=180.0, direction=(-1.0, 1.0), p=1.0),
        ],
        per_frame=[RandomSensorNoise(read_std=0.01 * s, shot_std=0.02 * s)],
    )


def _turbid(severity: float) -> Scenario:
    s = severity
    return Scenario(
        "turbid",
        s,
        per_window=[RandomUnderwaterTurbidity(s)],
        per_frame=[RandomMarineSnow(s), RandomSensorNoise(read_std=0.015 * s, shot_std=0.03 * s)],
    )


SCENARIOS = {"original": _original, "distortion": _distortion, "turbid": _turbid}


def build_scenario(name: str, severity: float | None = None) -> nn.Module:
    """Builds a scenario by name; ``"a+b"`` applies ``a`` then ``b``.

    Args:
        name: ``original``, ``distortion``, ``turbid`` or a ``+``-joined composition.
        severity: in [0, 1] for every part; ``None`` takes each part's :data:`DEFAULT_SEVERITY`.

    Returns:
        A module mapping a float (B, T, C, H, W) batch in [0, 1] to one of the same shape, dtype and device.
    """
    parts = name.split("+")
    for part in parts:
        if part not in SCENARIOS:
            raise ValueError(f"unknown scenario {part!r}; known: {sorted(SCENARIOS)} (compose with '+')")
    if severity is not None and not 0.0 <= severity <= 1.0:
        raise ValueError(f"severity must be in [0, 1], got {severity}")
    modules = [SCENARIOS[p](DEFAULT_SEVERITY[p] if severity is None else float(severity)) for p in parts]
    return modules[0] if len(modules) == 1 else nn.Sequential(*modules)
