"""Batch helpers between the loader and the network: uint8 -> float input, appearance jitter, and
seeded degradations."""

from __future__ import annotations

import logging
import math
import zlib

import kornia.augmentation as K
import torch
import torch.nn.functional as F
from torch import Tensor, nn

log = logging.getLogger(__name__)


def resize_frames(frames: Tensor, size: tuple[int, int]) -> Tensor:
    """Float frames (..., 1, H, W) resized to ``size`` = (W, H) (antialiased bilinear), clamped to [0, 1]."""
    if tuple(frames.shape[-2:]) == (size[1], size[0]):
        return frames
    flat = frames.reshape(-1, *frames.shape[-3:])
    resized = F.interpolate(flat, size=(size[1], size[0]), mode="bilinear", antialias=True, align_corners=False)
    return resized.reshape(*frames.shape[:-2], size[1], size[0]).clamp_(0.0, 1.0)


def to_network_input(frames: Tensor, size: tuple[int, int]) -> Tensor:
    """uint8 frames (..., 1, H, W) -> float in [0, 1] at ``size`` = (W, H) (antialiased bilinear)."""
    return resize_frames(frames.float().div_(255.0), size)


DEGRADATION_MIN_SIZE = (256, 192)
"""(W, H): the least resolution scenarios degrade at, so that blur, snow and noise act on sensor pixels."""


def degradation_size(image_size: tuple[int, int], source_size: tuple[int, int]) -> tuple[int, int]:
    """(W, H) to degrade frames at before the resize to ``image_size``: the smallest whole multiple
    of ``image_size`` that reaches :data:`DEGRADATION_MIN_SIZE` on both axes, no larger than the
    frames at hand (``source_size``), and at least ``image_size``.

    Example: 128 x 96 from 640 x 512 frames -> 256 x 192; 128 x 64 -> 384 x 192; 512 x 256 -> 512 x 256.
    """
    width, height = image_size
    factor = max(1, math.ceil(max(DEGRADATION_MIN_SIZE[0] / width, DEGRADATION_MIN_SIZE[1] / height)))
    while factor > 1 and (factor * width > source_size[0] or factor * height > source_size[1]):
        factor -= 1
    return factor * width, factor * height


def appearance_jitter(strength: float) -> nn.Module:
    """Random gamma, gain and brightness offset per window, the same on all of its frames.

    A training augmentation that leaves the geometry (and so the targets and the IMU) untouched: it
    shows the network seabeds brighter, darker, flatter or more contrasted than the generator draws.
    At ``strength`` 1: gamma in [0.70, 1.42], gain in [0.74, 1.35], offset in [-0.08, 0.08].

    Shape:
        (B, T, 1, H, W) in [0, 1] -> the same, clamped to [0, 1].

    Args:
        strength: in [0, 1] (0 is the identity).
    """
    if not 0.0 <= strength <= 1.0:
        raise ValueError(f"data.appearance must be in [0, 1], got {strength}")
    gamma, gain, offset = math.exp(0.35 * strength), math.exp(0.3 * strength), 0.08 * strength
    return K.VideoSequential(
        K.RandomGamma(gamma=(1 / gamma, gamma), gain=(1 / gain, gain), p=1.0),
        K.RandomBrightness(brightness=(1 - offset, 1 + offset), p=1.0),
        data_format="BTCHW",
        same_on_frame=True,
    )


def frame_sizes(data) -> dict:
    """``{"image_size", "cache_size"}`` of a data config: what a checkpoint records so that evaluation
    decodes and resizes frames exactly as training did."""
    cache = data.cache_size
    return {
        "image_size": [int(v) for v in data.image_size],
        "cache_size": None if cache is None else [int(v) for v in cache],
    }


def recorded_frames(frames: dict | None, image_size: list[int] | None, source: str) -> dict:
    """Data overrides that prepare frames as the checkpoint ``source`` was trained (``frames``), or at
    ``image_size`` when given (logged, since the network then sees frames it never trained on)."""
    if image_size is not None:
        log.warning(f"evaluating at {list(image_size)} instead of the size {source} records ({frames})")
        return {"image_size": list(image_size), "cache_size": list(image_size)}
    return dict(frames) if frames else {}


def degradation_seed(seed: int, scenario: str, sequence: str, index: int) -> int:
    """A stable seed for one window (or frame) of one sequence under one scenario.

    Args:
        seed: the run's degradation seed.
        scenario: the scenario's name.
        sequence: the sequence's short name (``h01``).
        index: the window's first frame row (or the frame's row).
    """
    return zlib.crc32(f"{seed}/{scenario}/{sequence}/{index}".encode())


def seeded(scenario: nn.Module, frames: Tensor, seed: int) -> Tensor:
    """Applies ``scenario`` with the global generators seeded to ``seed``, leaving their state as it was."""
    devices = [frames.device.index or 0] if frames.is_cuda else []
    with torch.random.fork_rng(devices=devices):
        torch.manual_seed(seed)
        return scenario(frames)
