"""Training throughput: the pose network's and the dehazer's real Lightning training steps on random
batches, timed per batch, for the plain path (fp32, contiguous, eager, ``bernoulli_`` dropout: the
reference implementations' way) and duvio's default path (bf16 autocast where the device computes in
bf16, channels_last, byte dropout), and the steps between them."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import lightning as L
import torch
from torch import nn
from torch.utils.data import DataLoader

from duvio.benchmark.timing import BatchTimer
from duvio.config import compose_command
from duvio.hardware import auto_precision
from duvio.models.derotation import HARBOR_CAMERA
from duvio.models.dropout import ByteDropout
from duvio.tasks.dehaze import DehazeGAN
from duvio.tasks.pose import PoseTask


@dataclass(frozen=True)
class TrainingPath:
    """How a training step runs.

    Attributes:
        name: its key in ``duvio-bench``'s report.
        bf16: bf16 autocast where the device computes in bf16 (:func:`duvio.hardware.auto_precision`).
        channels_last: the visual encoder in channels_last memory format.
        byte_dropout: :class:`duvio.models.dropout.ByteDropout` instead of :class:`torch.nn.Dropout`.
        compiled: the visual encoder through :func:`torch.compile` (its compile falls in the warm-up).
    """

    name: str
    bf16: bool
    channels_last: bool
    byte_dropout: bool
    compiled: bool = False


PLAIN = TrainingPath("plain", bf16=False, channels_last=False, byte_dropout=False)
DEFAULT = TrainingPath("default", bf16=True, channels_last=True, byte_dropout=True)
ABLATION = (
    PLAIN,
    TrainingPath("bf16", bf16=True, channels_last=False, byte_dropout=False),
    TrainingPath("bf16_channels_last", bf16=True, channels_last=True, byte_dropout=False),
    DEFAULT,
)
"""The optimisations one at a time, in the order they were added."""
COMPILED = TrainingPath("default_compiled", bf16=True, channels_last=True, byte_dropout=True, compiled=True)


def precision_of(path: TrainingPath, accelerator: str) -> str:
    return auto_precision(accelerator) if path.bf16 else "32-true"


def follow_path(module: nn.Module, path: TrainingPath) -> None:
    """Sets ``module``'s pose network (if any) to ``path``'s memory format, dropout and compilation."""
    networks = [child for child in module.modules() if hasattr(child, "set_memory_format")]
    for network in networks:
        network.set_memory_format(torch.channels_last if path.channels_last else torch.contiguous_format)
        if path.compiled:
            network.visual = torch.compile(network.visual)
    if not path.byte_dropout:
        for parent in list(module.modules()):
            for name, child in parent.named_children():
                if isinstance(child, ByteDropout):
                    setattr(parent, name, nn.Dropout(child.p))


def timed_fit(module: L.LightningModule, batches: list[dict], precision: str, accelerator: str, warmup: int) -> float:
    """Median seconds per training batch of ``module`` over ``batches`` (the first ``warmup`` untimed)."""
    timer = BatchTimer(warmup)
    trainer = L.Trainer(
        max_epochs=1, limit_train_batches=len(batches), limit_val_batches=0, num_sanity_val_steps=0, precision=precision,
        accelerator=accelerator, devices=1, logger=False, enable_checkpointing=False, enable_progress_bar=False,
        enable_model_summary=False, callbacks=[timer],
    )
    trainer.fit(module, DataLoader(batches, batch_size=None))
    return timer.median()


def _items_per_s(
    module: L.LightningModule, batch: Callable[[], dict], batch_size: int, path: TrainingPath, warmup: int, repeats: int, accelerator: str
) -> float:
    batches = [batch() for _ in range(warmup + repeats)]
    return batch_size / timed_fit(module, batches, precision_of(path, accelerator), accelerator, warmup)


def pose_windows_per_s(
    overrides: list[str], path: TrainingPath, batch_size: int, warmup: int, repeats: int, accelerator: str, seed: int = 0
) -> float:
    """Training windows per second of the ``duvio-train`` preset that ``overrides`` compose."""
    cfg = compose_command("train", [*overrides, f"data.batch_size={batch_size}"])
    torch.manual_seed(seed)
    task = PoseTask.from_config(cfg)
    if cfg.model.derotate:  # duvio-train takes the training data's camera; random frames take the harbor's
        task.net.set_camera(HARBOR_CAMERA)
    follow_path(task, path)
    (width, height), frames = cfg.data.image_size, cfg.data.seq_len

    def batch() -> dict:
        return {
            "frames": torch.rand(batch_size, frames, 1, height, width),
            "imu": torch.randn(batch_size, frames - 1, cfg.model.imu_window, 6),
            "target": 0.01 * torch.randn(batch_size, frames - 1, 6),
            "gyro_rotation": 0.01 * torch.randn(batch_size, frames - 1, 3),
        }

    return _items_per_s(task, batch, batch_size, path, warmup, repeats, accelerator)


def dehazer_frames_per_s(
    overrides: list[str], path: TrainingPath, batch_size: int, warmup: int, repeats: int, accelerator: str, seed: int = 0
) -> float:
    """Training frames per second (generator and discriminator steps) of a ``duvio-train-dehazer`` preset."""
    cfg = compose_command("train_dehazer", [*overrides, f"data.batch_size={batch_size}"])
    torch.manual_seed(seed)
    width, height = cfg.data.image_size

    def batch() -> dict:
        return {"degraded": torch.rand(batch_size, 1, height, width), "clean": torch.rand(batch_size, 1, height, width)}

    return _items_per_s(DehazeGAN.from_config(cfg), batch, batch_size, path, warmup, repeats, accelerator)
