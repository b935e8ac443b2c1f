"""Release a trained pose checkpoint: the weights and hyperparameters only, loadable by ``duvio-eval``.

Usage: ``python -m duvio.training.release RUN/checkpoints/last.ckpt OUT.ckpt`` (drops the optimiser,
schedule and callback states, which only resuming needs; the file is written atomically).
"""

from __future__ import annotations

import sys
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


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 2:
        sys.exit(f"usage: python -m duvio.training.release SOURCE.ckpt TARGET.ckpt\n{__doc__}")
    released = release(Path(args[0]), Path(args[1]))
    size = Path(args[1]).stat().st_size / 2**20
    print(f"wrote {args[1]} ({size:.1f} MiB, epoch {released.get('epoch')}, step {released.get('global_step')})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
