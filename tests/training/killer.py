"""A callback that SIGKILLs its own process once, at the first training batch of a given epoch: a kill at
a known moment (after the previous epoch's checkpoint is written), with no sleeps or polling."""

from __future__ import annotations

import os
import signal
from pathlib import Path

from lightning.pytorch import Callback


class KillOnce(Callback):
    """Kills the process at batch 0 of ``epoch`` unless ``marker`` exists (it is created first, so the
    rerun of the same command goes on)."""

    def __init__(self, epoch: int, marker: str) -> None:
        self.epoch, self.marker = epoch, Path(marker)

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx: int) -> None:
        if trainer.current_epoch == self.epoch and batch_idx == 0 and not self.marker.exists():
            self.marker.touch()
            os.kill(os.getpid(), signal.SIGKILL)
