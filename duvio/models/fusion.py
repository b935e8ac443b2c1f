"""How the pose network joins its visual and inertial features before the LSTM.

* ``concat``: the two side by side (the paper's);
* ``soft``: side by side, each feature weighted by a learned gate in (0, 1) computed from both
  (VS-VIO's soft fusion), so the network can turn down a modality whose input looks unlike training.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

FUSIONS = ("concat", "soft")


class SoftFusion(nn.Module):
    """Concatenated features times ``sigmoid(Linear(concatenated))``.

    Shape:
        (..., V) visual and (..., I) inertial features -> (..., V + I).

    Args:
        dim: V + I.
    """

    def __init__(self, dim: int) -> None:
        super().__init__()
        self.gate = nn.Linear(dim, dim)

    def forward(self, visual: Tensor, inertial: Tensor) -> Tensor:
        joined = torch.cat([visual, inertial], dim=-1)
        return joined * torch.sigmoid(self.gate(joined))


class ConcatFusion(nn.Module):
    """The features side by side (no parameters).

    Shape:
        (..., V) visual and (..., I) inertial features -> (..., V + I).
    """

    def forward(self, visual: Tensor, inertial: Tensor) -> Tensor:
        return torch.cat([visual, inertial], dim=-1)


def build_fusion(name: str, dim: int) -> nn.Module:
    """The fusion ``name`` (one of :data:`FUSIONS`) of features that are ``dim`` wide together."""
    if name not in FUSIONS:
        raise ValueError(f"model.fusion={name!r} is out of range: allowed one of {FUSIONS}")
    return SoftFusion(dim) if name == "soft" else ConcatFusion()
