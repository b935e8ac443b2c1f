"""The learning-rate schedules both tasks offer, written once."""

from __future__ import annotations

import torch

SCHEDULES = ("constant", "cosine")


def check_schedule(name: str) -> None:
    """Fails naming the known schedules."""
    if name not in SCHEDULES:
        raise ValueError(f"unknown schedule {name!r}; known: {SCHEDULES}")


def cosine_schedules(optimizers: list[torch.optim.Optimizer], steps: int, lr: float, final_lr_ratio: float) -> list:
    """One per-step cosine decay to ``lr * final_lr_ratio`` over ``steps`` for each optimiser."""
    return [torch.optim.lr_scheduler.CosineAnnealingLR(o, max(1, steps), eta_min=lr * final_lr_ratio) for o in optimizers]
