"""Classical dehazing baselines on (N, 1, H, W) float images in [0, 1], on any device."""

from __future__ import annotations

from collections.abc import Callable

import torch.nn.functional as F
from kornia.enhance import equalize_clahe
from kornia.filters import guided_blur
from torch import Tensor


def identity(images: Tensor) -> Tensor:
    """No processing."""
    return images


def clahe(images: Tensor, clip_limit: float = 2.0, grid: tuple[int, int] = (8, 8)) -> Tensor:
    """Contrast-limited adaptive histogram equalisation (kornia)."""
    return equalize_clahe(images, clip_limit=clip_limit, grid_size=grid)


def dark_channel(images: Tensor, patch: int = 15) -> Tensor:
    """Minimum over channels and a ``patch`` x ``patch`` neighbourhood."""
    minimum = images.min(dim=1, keepdim=True).values
    return -F.max_pool2d(-minimum, patch, stride=1, padding=patch // 2)


def dark_channel_prior(
    images: Tensor, patch: int = 15, omega: float = 0.95, t0: float = 0.1, radius: int = 30, eps: float = 1e-3
) -> Tensor:
    """He et al.'s dark channel prior: airlight = the brightest input pixel among the 0.1 % of highest dark channel,
    transmission ``1 - omega * dark(I / A)`` refined by a guided filter, then ``J = (I - A) / max(t, t0) + A``.
    """
    n = images.shape[0]
    dark = dark_channel(images, patch).flatten(1)
    count = max(1, int(dark.shape[1] * 0.001))
    brightest = dark.topk(count, dim=1).indices
    airlight = images.flatten(2).mean(1).gather(1, brightest).max(1).values.clamp(min=1e-3).view(n, 1, 1, 1)
    transmission = 1.0 - omega * dark_channel(images / airlight, patch)
    guide = images.mean(dim=1, keepdim=True)
    refined = guided_blur(guide, transmission, 2 * radius + 1, eps)
    return ((images - airlight) / refined.clamp(min=t0) + airlight).clamp(0.0, 1.0)


BASELINES: dict[str, Callable[[Tensor], Tensor]] = {
    "identity": identity,
    "clahe": clahe,
    "dark_channel_prior": dark_channel_prior,
}
