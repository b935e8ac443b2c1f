"""Dehazer checkpoints: the generator that the pose pipeline puts, frozen, in front of its encoder.

A dehazer file is a ``torch.save`` dict ``{"format": DEHAZER_FORMAT, "spec": {"name": ..., **kwargs},
"state_dict": ...}``; :func:`build_dehazer` rebuilds the architecture from the spec through a registry.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import torch
from torch import Tensor, nn

from duvio.atomic import atomic_path

DEHAZER_FORMAT = "duvio-dehazer-1"


class IdentityDehazer(nn.Module):
    """Returns frames unchanged (the "no dehazer" stand-in with the dehazer interface)."""

    def forward(self, frames: Tensor) -> Tensor:
        """(N, C, H, W) in [0, 1] -> the same."""
        return frames


DEHAZERS: dict[str, Callable[..., nn.Module]] = {"identity": IdentityDehazer}


def build_dehazer(spec: dict) -> nn.Module:
    """Builds a dehazer from ``{"name": ..., **kwargs}``; unknown names fail with the known ones."""
    kwargs = dict(spec)
    name = kwargs.pop("name", None)
    if name not in DEHAZERS:
        raise KeyError(f"unknown dehazer {name!r}; known: {sorted(DEHAZERS)}")
    return DEHAZERS[name](**kwargs)


def save_dehazer(path: str | os.PathLike, spec: dict, module: nn.Module) -> None:
    """Writes a dehazer file atomically."""
    with atomic_path(path) as tmp:
        torch.save({"format": DEHAZER_FORMAT, "spec": dict(spec), "state_dict": module.state_dict()}, tmp)


def read_dehazer(path: str | os.PathLike) -> tuple[dict, dict]:
    """Reads a dehazer file -> (spec, state_dict), with a clear error for anything else."""
    path = Path(path).expanduser()
    if not path.is_file():
        raise FileNotFoundError(f"{path}: dehazer checkpoint not found")
    content = torch.load(path, map_location="cpu", weights_only=True)
    if not isinstance(content, dict) or content.get("format") != DEHAZER_FORMAT:
        raise ValueError(f"{path}: not a duvio dehazer file (expected format {DEHAZER_FORMAT!r})")
    return content["spec"], content["state_dict"]


def frozen(module: nn.Module) -> nn.Module:
    """Puts a module in eval mode with gradients off."""
    module.eval()
    for parameter in module.parameters():
        parameter.requires_grad_(False)
    return module


def load_dehazer(path: str | os.PathLike) -> tuple[dict, nn.Module]:
    """Loads a dehazer file -> (spec, frozen module in eval mode)."""
    spec, state = read_dehazer(path)
    module = build_dehazer(spec)
    module.load_state_dict(state)
    return spec, frozen(module)
