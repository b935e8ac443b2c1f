"""The learning-rate schedules both tasks offer, written once."""

from __future__ import annotations

import math

import torch

SCHEDULES = ("constant", "cosine")


def check_schedule(name: str) -> None:
    """Fails naming the known schedules."""
    if name not in SCHEDULES:
        raise ValueError(f"unknown schedule {name!r}; known: {SCHEDULES}")


class CosineDecay(torch.optim.lr_scheduler.LambdaLR):
    """Per step, each parameter group's learning rate falls along a cosine from its own value to
    ``final_lr_ratio`` times it over ``steps`` (and stays there)."""

    def __init__(self, optimizer: torch.optim.Optimizer, steps: int, final_lr_ratio: float) -> None:
        steps = max(1, steps)
        super().__init__(optimizer, lambda step: final_lr_ratio + (1.0 - final_lr_ratio) * (1.0 + math.cos(math.pi * min(step, steps) / steps)) / 2.0)

    def load_state_dict(self, state_dict: dict) -> None:
        """Also takes the state of the ``CosineAnnealingLR`` that runs saved before (its position)."""
        super().load_state_dict({"lr_lambdas": [None] * len(self.lr_lambdas), **state_dict})


def cosine_schedules(optimizers: list[torch.optim.Optimizer], steps: int, final_lr_ratio: float) -> list:
    """One per-step :class:`CosineDecay` over ``steps`` for each optimiser."""
    return [CosineDecay(o, steps, final_lr_ratio) for o in optimizers]
