"""Underwater disturbances as kornia augmentations on (B, T, C, H, W) batches in [0, 1].

Three scenarios, as in the paper: ``original`` (unchanged), ``distortion`` (refraction-like elastic
warping with ripples, motion blur, sensor noise) and ``turbid`` (a scattering medium after the underwater image formation
model, marine snow, low-light noise). Each has a ``severity`` in [0, 1] (0 = no effect); ``None``
takes :data:`DEFAULT_SEVERITY`, the condition used for the paper's experiments. Scenarios compose
with ``+`` (``"distortion+turbid"``).

Temporal consistency: within one window (the T axis) the warp, the medium, the light and the
marine snow are drawn once and shared by its frames (the medium's density and the snow drift from
frame to frame); noise is drawn per frame. All draws come from torch's global generator, so
``torch.manual_seed(s)`` before a call fixes the result on a given device.

Turbid image formation: :mod:`duvio.formation`; its ranges: :class:`duvio.config.WaterConfig`
(``conf/scenario/water/``). Degrade frames at 256 x 192 or more (:func:`duvio.data.transforms.degradation_size`):
the wide PSF, the snow and the noise are defined per pixel of the sensor, not of the network.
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

from duvio.config import WaterConfig, check_water
from duvio.formation import auto_gain_sensor, drifting_density, medium_maps, turbid_medium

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


def _lit_by_snow(radiance: Tensor, snow: Tensor | None) -> Tensor:
    """The marine snow screened over the radiance (``None``: no snow)."""
    return radiance if snow is None else 1.0 - (1.0 - radiance) * (1.0 - snow)


class RandomTurbidWater(nn.Module):
    """Turbid water (:mod:`duvio.formation`) on (B, T, C, H, W) windows, at the frames' own resolution.

    Per window: one medium whose density map drifts slowly from frame to frame, one light level,
    and one field of marine snow that persists and drifts with a common current (so it makes false
    motion). Per frame: the sensor's noise, before the auto-gain. All draws come from torch's global
    generator (the parameters on the CPU, the noise on the frames' device).

    Args:
        severity: 0 (clear water) to 1 (extreme turbidity).
        water: the ranges the parameters are drawn from.
    """

    def __init__(self, severity: float, water: WaterConfig) -> None:
        super().__init__()
        self.severity = severity
        self.water = water

    def generate_parameters(self, windows: int, frames: int, height: int, width: int) -> dict[str, Tensor]:
        """One draw per window (shapes (B,) unless said); ``drift`` and ``snow_velocity`` are per frame."""
        n, s, w = windows, self.severity, self.water

        def uniform(bounds, *shape: int) -> Tensor:
            return torch.empty(n, *shape).uniform_(float(bounds[0]), float(bounds[1]))

        def heading(*shape: int) -> Tensor:
            angle = torch.empty(n, *shape).uniform_(0.0, 2 * math.pi)
            return torch.stack([torch.cos(angle), torch.sin(angle)], dim=-1)

        beta = s * uniform(w.beta)
        count = max(1, round(s * w.snow_particles * height * width / (512 * 256))) if w.snow_particles > 0 else 0
        current = heading(1) * uniform(w.snow_speed, 1, 1) * torch.tensor([height / width, 1.0])  # (B, 1, 2)
        return {
            "altitude_m": uniform(w.altitude_m),
            "beta_direct": beta,
            "beta_backscatter": beta * uniform(w.backscatter_ratio),
            "veil": uniform(w.veil),
            "medium": diamond_square((n, 1, 17, 33), roughness=0.6),
            "drift": heading() * s * w.density_drift * torch.rand(n, 1),  # (B, 2) per frame
            "forward_scatter": uniform(w.forward_scatter),
            "psf_width": uniform(w.psf_width),
            "light": uniform(w.light) ** s,
            "snow_start": torch.rand(n, count, 2),
            "snow_velocity": current * (1.0 + w.snow_spread * torch.randn(n, count, 2)),  # (B, P, 2) per frame
            "snow_brightness": uniform(w.snow_brightness, count) * math.sqrt(s),
            "snow_large": torch.rand(n, count) < 0.2,
        }

    def draw(self, video: Tensor) -> dict[str, Tensor]:
        """:meth:`generate_parameters` for (B, T, C, H, W) ``video``, on its device and in its dtype."""
        b, t, _, h, w = video.shape
        return {k: v.to(video.device, video.dtype if v.is_floating_point() else v.dtype)
                for k, v in self.generate_parameters(b, t, h, w).items()}

    def medium(self, video: Tensor, p: dict[str, Tensor]) -> tuple[Tensor, Tensor]:
        """The drawn medium (``p`` from :meth:`draw`) on each frame of ``video``.

        Shape:
            (B, T, C, H, W) -> (B * T, 1, H, W) transmission and (B * T, 1, H, W) backscatter.
        """
        b, t, _, h, w = video.shape
        steps = torch.arange(t, device=video.device, dtype=video.dtype)[None, :, None]  # (1, T, 1)
        density = drifting_density(p["medium"], steps * p["drift"][:, None], h, w)
        density = 1.0 + self.water.density_contrast * (2.0 * density - 1.0)
        return medium_maps(*(p[k].repeat_interleave(t, dim=0) for k in ("altitude_m", "beta_direct", "beta_backscatter", "veil")),
                           density)

    def radiance(self, video: Tensor, p: dict[str, Tensor]) -> Tensor:
        """What reaches the sensor under full light: the medium, then the marine snow.

        Shape:
            (B, T, C, H, W) -> (B * T, C, H, W).
        """
        return _lit_by_snow(self._through_medium(video, p), self._snow(video, p))

    def _through_medium(self, video: Tensor, p: dict[str, Tensor]) -> Tensor:
        """The frames through the drawn medium, forward scatter included: (B, T, C, H, W) -> (B * T, C, H, W)."""
        t, w = video.shape[1], video.shape[-1]
        transmission, backscatter = self.medium(video, p)
        return turbid_medium(video.flatten(0, 1), transmission, backscatter, p["forward_scatter"].repeat_interleave(t, dim=0),
                             p["psf_width"].repeat_interleave(t, dim=0) * w)

    def _snow(self, video: Tensor, p: dict[str, Tensor]) -> Tensor | None:
        """The drawn marine snow on each frame, (B * T, 1, H, W) in [0, 1]; ``None`` without particles."""
        if p["snow_start"].shape[1] == 0:  # water.snow_particles=0
            return None
        b, t, _, h, w = video.shape

        def per_frame(x: Tensor) -> Tensor:
            return x.repeat_interleave(t, dim=0)

        steps = torch.arange(t, device=video.device, dtype=video.dtype)[None, :, None]  # (1, T, 1)
        moved = p["snow_start"][:, None] + steps[..., None] * p["snow_velocity"][:, None]  # (B, T, P, 2)
        centre = torch.remainder(moved, 1.0).flatten(0, 1) * video.new_tensor([w - 1, h - 1])
        sigma = torch.where(p["snow_large"], 3.0, 0.7).to(video.dtype) * h / 256.0
        return splat_gaussians(b * t, h, w, centre, per_frame(sigma), per_frame(p["snow_brightness"])).clamp(0.0, 1.0)

    def sense(self, video: Tensor, radiance: Tensor, p: dict[str, Tensor], noise: Tensor | None = None) -> Tensor:
        """The low-light camera (:func:`duvio.formation.auto_gain_sensor`) on :meth:`radiance`, fresh noise per frame.

        Args:
            video: the clean frames (their brightness is what the auto-gain restores).
            radiance: :meth:`radiance` of them.
            p: :meth:`draw` of them.
            noise: the sensor's standard normal draws, shaped like ``radiance`` (``None``: drawn here).

        Shape:
            (B, T, C, H, W) clean video and (B * T, C, H, W) radiance -> (B, T, C, H, W).
        """
        s, water = self.severity, self.water
        light = p["light"].repeat_interleave(video.shape[1], dim=0)
        frames = auto_gain_sensor(radiance, light, video.flatten(0, 1).mean(dim=(1, 2, 3)), s * water.read_std,
                                  s * water.shot_std, water.max_gain, torch.randn_like(radiance) if noise is None else noise)
        return frames.view(video.shape)

    def with_snow_share(self, video: Tensor, p: dict[str, Tensor] | None = None, noise: float = 0.0) -> tuple[Tensor, Tensor]:
        """The frames :meth:`forward` makes (the same draws) and the marine snow's share of them: the frames
        less the same windows rendered without their snow (the same medium, light and noise).

        Args:
            video: the clean frames.
            p: :meth:`draw` of them (``None``: drawn here).
            noise: how much of the sensor's noise the share counts too, 0 to 1: the frames less the same windows
                rendered without their snow and with their noise draws times ``1 - noise`` (1: what a snow
                remover and denoiser would take out; ``1 - 1 / sqrt(N)``: what averaging N aligned frames of
                independent noise would take out of it).

        Shape:
            (B, T, C, H, W) -> two (B, T, C, H, W).
        """
        if not 0.0 <= noise <= 1.0:
            raise ValueError(f"noise is the share of the sensor's noise counted, in [0, 1], not {noise}")
        p = self.draw(video) if p is None else p
        snowless = self._through_medium(video, p)
        radiance = _lit_by_snow(snowless, self._snow(video, p))
        draws = torch.randn_like(radiance)
        frames = self.sense(video, radiance, p, draws)
        return frames, frames - self.sense(video, snowless, p, draws * (1.0 - float(noise)))

    def forward(self, video: Tensor) -> Tensor:
        """(B, T, C, H, W) float in [0, 1] -> the same."""
        p = self.draw(video)
        return self.sense(video, self.radiance(video, p), p)

    def extra_repr(self) -> str:
        return f"severity={self.severity}"


class EveryFrame(nn.Module):
    """Applies image augmentations to every frame of (B, T, C, H, W) windows, each with its own draw."""

    def __init__(self, *augmentations: nn.Module) -> None:
        super().__init__()
        self.augmentations = nn.Sequential(*augmentations)

    def forward(self, video: Tensor) -> Tensor:
        return self.augmentations(video.flatten(0, 1)).view(video.shape)


class Scenario(nn.Module):
    """A disturbance on (B, T, C, H, W) batches: stages applied in turn, each on whole windows.

    Args:
        name: the scenario's name.
        severity: in [0, 1]; 0 returns the input unchanged.
        stages: modules mapping (B, T, C, H, W) windows in [0, 1] to the same.
        draws_as: the scenario whose random draws this one's windows take (:func:`draws_name`): a variant
            that renders another scenario's draws and then changes the frames (a study's oracle or
            remover) names it, so that one evaluation sets the two on the same windows. ``None``: its own.
    """

    def __init__(self, name: str, severity: float, stages: list[nn.Module], draws_as: str | None = None) -> None:
        super().__init__()
        self.name = name
        self.severity = severity
        self.stages = nn.Sequential(*stages)
        self.draws_as = draws_as

    def forward(self, frames: Tensor) -> Tensor:
        """(B, T, C, H, W) in [0, 1] -> the same shape, dtype and device."""
        _check_video(frames)
        if self.severity == 0.0:
            return frames
        return self.stages(frames.float()).clamp(0.0, 1.0).to(frames.dtype)

    def extra_repr(self) -> str:
        return f"name={self.name!r}, severity={self.severity}"


def _original(severity: float, water: WaterConfig) -> Scenario:
    return Scenario("original", 0.0, [])


def _distortion(severity: float, water: WaterConfig) -> Scenario:
    s = severity
    blur = 2 * round(1 + 3 * s) + 1
    per_window = K.VideoSequential(
        RandomRefraction(s),
        K.RandomMotionBlur(kernel_size=blur, angle=180.0, direction=(-1.0, 1.0), p=1.0),
        data_format="BTCHW",
        same_on_frame=True,
    )
    return Scenario("distortion", s, [per_window, EveryFrame(RandomSensorNoise(read_std=0.01 * s, shot_std=0.02 * s))])


def _turbid(severity: float, water: WaterConfig) -> Scenario:
    return Scenario("turbid", severity, [RandomTurbidWater(severity, water)])


SCENARIOS = {"original": _original, "distortion": _distortion, "turbid": _turbid}


def build_scenario(name: str, severity: float | None = None, water: WaterConfig | None = None) -> nn.Module:
    """Builds a scenario by name; ``"a+b"`` applies ``a`` then ``b``.

    Args:
        name: ``original``, ``distortion``, ``turbid`` or a ``+``-joined composition.
        severity: in [0, 1] for every part; ``None`` takes each part's :data:`DEFAULT_SEVERITY`.
        water: the ``turbid`` scenario's ranges (``None``: :class:`duvio.config.WaterConfig`'s defaults).

    Returns:
        A module mapping a float (B, T, C, H, W) batch in [0, 1] to one of the same shape, dtype and device.
    """
    parts = name.split("+")
    for part in parts:
        if part not in SCENARIOS:
            raise ValueError(f"unknown scenario {part!r}; known: {sorted(SCENARIOS)} (compose with '+')")
    if severity is not None and not 0.0 <= severity <= 1.0:
        raise ValueError(f"severity must be in [0, 1], got {severity}")
    water = WaterConfig() if water is None else water
    check_water(water)
    modules = [SCENARIOS[p](DEFAULT_SEVERITY[p] if severity is None else float(severity), water) for p in parts]
    return modules[0] if len(modules) == 1 else nn.Sequential(*modules)


def degrade_with_snow_share(scenario: nn.Module, video: Tensor, noise: float = 0.0) -> tuple[Tensor, Tensor]:
    """A built scenario's frames and the marine snow's share of them (:meth:`RandomTurbidWater.with_snow_share`,
    with that share of the sensor's noise counted in it; zero where the scenario draws no turbid water).

    Raises:
        ValueError: for a composition that holds turbid water (the snow's share after its other parts is not defined).

    Shape:
        (B, T, C, H, W) float in [0, 1] -> two (B, T, C, H, W), in ``video``'s dtype.
    """
    waters = [m for m in scenario.modules() if isinstance(m, RandomTurbidWater)]
    if not waters or not changes_frames(scenario):
        return scenario(video), torch.zeros_like(video)
    if not (isinstance(scenario, Scenario) and len(scenario.stages) == 1):
        raise ValueError("the marine snow's share is known for the turbid scenario alone, not inside a composition")
    _check_video(video)
    frames, share = waters[0].with_snow_share(video.float(), noise=noise)
    return frames.to(video.dtype), share.to(video.dtype)


def draws_name(scenario: nn.Module, name: str) -> str:
    """The name a built scenario's windows are seeded by (:func:`duvio.data.transforms.degradation_seed`):
    the ``draws_as`` of a :class:`Scenario` that names one, else ``name`` (what it was built by)."""
    return getattr(scenario, "draws_as", None) or name


def changes_frames(scenario: nn.Module) -> bool:
    """Whether a built scenario alters frames at all (``original`` and severity 0 do not)."""
    return any(part.severity > 0 for part in scenario.modules() if isinstance(part, Scenario))
