"""Checkpoints written so that a full disk or a kill at any moment leaves the old file or the new one."""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import Any

import torch
from lightning.fabric.plugins import TorchCheckpointIO

from duvio.errors import atomic_path, require_space


class AtomicCheckpointIO(TorchCheckpointIO):
    """Lightning's torch checkpoints, each serialised in memory, checked against the free space, written
    to a temporary file beside its target, flushed to disk, and renamed into place (a rename within one
    folder is atomic; Lightning's own write is not)."""

    def save_checkpoint(self, checkpoint: dict[str, Any], path: str | os.PathLike, storage_options: Any | None = None) -> None:
        if storage_options is not None:
            raise TypeError(f"{type(self).__name__} takes no storage_options, got {storage_options!r}")
        buffer = io.BytesIO()  # serialised first: torch's writer turns a full disk into an unrelated RuntimeError
        torch.save(checkpoint, buffer)
        target = Path(path)
        require_space(target.parent, buffer.tell(), f"the checkpoint {target.name}")
        with atomic_path(target) as tmp:
            with open(tmp, "wb") as handle:
                handle.write(buffer.getbuffer())
                handle.flush()
                os.fsync(handle.fileno())
