"""Release a trained pose checkpoint: the weights and hyperparameters only, loadable by ``duvio-eval``
(``duvio-release``; drops the optimiser, schedule and callback states, which only resuming needs; the
file is written atomically)."""

from __future__ import annotations

from pathlib import Path

import torch

from duvio.errors import atomic_path, read_torch_file

KEPT = ("state_dict", "hyper_parameters", "pytorch-lightning_version", "epoch", "global_step")
"""What a released checkpoint keeps (what ``LightningModule.load_from_checkpoint`` needs, and its age)."""


def release(source: Path, target: Path) -> dict:
    """Writes the released copy of ``source`` to ``target`` and returns it."""
    checkpoint = read_torch_file(source, "checkpoint")
    missing = [key for key in ("state_dict", "hyper_parameters") if key not in checkpoint]
    if missing:
        raise ValueError(f"{source}: not a Lightning checkpoint (no {', '.join(missing)})")
    released = {key: checkpoint[key] for key in KEPT if key in checkpoint}
    with atomic_path(target) as tmp:
        torch.save(released, tmp)
    return released
