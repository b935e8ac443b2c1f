"""Study: the release behind a blind marine-snow remover, a grey opening of the raw turbid frames.

The oracle ladder (``oracle_inversion.py``) found the marine snow to be what keeps an inversion from
helping. A grey opening (erosion, then dilation) removes bright details smaller than its square
footprint, such as small flakes, and flattens the seabed's bright texture of that size as well.
``turbid_opened3`` and ``turbid_opened5`` are ``turbid`` followed by a 3 x 3 or 5 x 5 opening at the
degradation size (before the resize to the network's size); no dehazer. One ``duvio-eval`` run per
severity with them beside raw ``turbid``, so the ratios pair the same windows; then the table.

Usage: python experiments/dehazing_effect/snow_opening.py OUT_DIR [duvio-eval OVERRIDE ...]
    (defaults: the release, h01/h07/h08/h09, severities 0.75 and 1.0) -> OUT_DIR/snow_opening.md
"""

import sys
from pathlib import Path

import torch
from kornia.morphology import opening
from oracle_inversion import beside_turbid
from torch import Tensor, nn

import duvio.scenarios
from duvio.scenarios import RandomTurbidWater, Scenario

OPENINGS = {"turbid_opened3": 3, "turbid_opened5": 5}
"""Each variant's square footprint, pixels at the degradation size."""


class Opening(nn.Module):
    """A grey opening of every frame of (B, T, C, H, W) windows with a ``size`` x ``size`` footprint."""

    def __init__(self, size: int) -> None:
        super().__init__()
        self.size = size

    def forward(self, video: Tensor) -> Tensor:
        kernel = torch.ones(self.size, self.size, device=video.device, dtype=video.dtype)
        return opening(video.flatten(0, 1), kernel).view(video.shape)


def register() -> None:
    """Makes the names of :data:`OPENINGS` scenarios that ``duvio-eval`` accepts."""
    for name, size in OPENINGS.items():
        duvio.scenarios.SCENARIOS[name] = lambda s, w, n=name, k=size: Scenario(n, s, [RandomTurbidWater(s, w), Opening(k)], draws_as="turbid")


if __name__ == "__main__":
    register()
    beside_turbid(Path(sys.argv[1]), list(OPENINGS), sys.argv[2:], "snow_opening.md")
