"""Dropout whose CPU mask is drawn as random bytes: the same element-wise Bernoulli dropout as
:class:`torch.nn.Dropout`, 2.3x faster forward and backward on a CPU, where ``bernoulli_`` was a
quarter of the paper network's training step (``duvio-bench``).

One 64-bit random word gives the coins of eight elements, so ``p`` is rounded to a multiple of
1/256 (0.2 -> 0.1992). On other devices :func:`torch.nn.functional.dropout` runs as it is.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

LEVELS = 256
"""Values of one random byte: ``p`` is rounded to a multiple of ``1 / LEVELS``."""


def random_bytes_like(x: Tensor) -> Tensor:
    """Uniform random uint8 of ``x``'s shape, laid out as ``x`` (contiguous or channels_last), from
    torch's generator (``torch.manual_seed`` fixes them)."""
    count = x.numel()
    words = torch.randint(-(2**63), 2**63 - 1, ((count + 7) // 8,), dtype=torch.int64, device=x.device)
    flat = words.view(torch.uint8)[:count]
    if x.dim() == 4 and not x.is_contiguous() and x.is_contiguous(memory_format=torch.channels_last):
        n, c, h, w = x.shape
        return flat.view(n, h, w, c).permute(0, 3, 1, 2)
    return flat.view(x.shape)


def byte_dropout(x: Tensor, p: float, training: bool = True) -> Tensor:
    """Zeroes each element with probability ``p`` (rounded to 1/256) and scales the rest by 1 / (1 - p).

    Shape:
        - x: any; the output has its shape, dtype and memory format.
    """
    if not 0.0 <= p <= 1.0:
        raise ValueError(f"dropout probability must be in [0, 1], got {p}")
    if not training or p == 0.0:
        return x
    if x.device.type != "cpu":
        return F.dropout(x, p, training=True)
    dropped = round(p * LEVELS)
    if dropped == 0:
        return x
    if dropped == LEVELS:
        return x * 0.0
    keep = (random_bytes_like(x) >= dropped).to(x.dtype).mul_(LEVELS / (LEVELS - dropped))
    return x * keep


class ByteDropout(nn.Dropout):
    """:class:`torch.nn.Dropout` with :func:`byte_dropout`'s fast mask on a CPU (same ``p`` and state dict)."""

    def forward(self, x: Tensor) -> Tensor:
        return byte_dropout(x, self.p, self.training)
