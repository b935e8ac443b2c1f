"""Timing helpers: the median time of repeated calls, a Lightning callback that times training
batches, and the process's peak memory."""

from __future__ import annotations

import resource
import statistics
import sys
import time
from collections.abc import Callable

import lightning as L
import torch


def synchronize(device: torch.device) -> None:
    """Waits for the device's queued work (CUDA runs asynchronously)."""
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def median_seconds(call: Callable[[], object], warmup: int, repeats: int, device: torch.device = torch.device("cpu")) -> float:
    """Median wall time of ``repeats`` calls after ``warmup`` untimed ones."""
    if repeats < 1:
        raise ValueError(f"repeats must be at least 1, got {repeats}")
    for _ in range(warmup):
        call()
    times = []
    for _ in range(repeats):
        synchronize(device)
        started = time.perf_counter()
        call()
        synchronize(device)
        times.append(time.perf_counter() - started)
    return statistics.median(times)


class BatchTimer(L.Callback):
    """Wall time of each training batch (forward, backward and optimiser steps), after ``warmup`` batches."""

    def __init__(self, warmup: int) -> None:
        self.warmup = warmup
        self.times: list[float] = []
        self._started = 0.0

    def on_train_batch_start(self, trainer: L.Trainer, pl_module: L.LightningModule, batch, batch_idx: int) -> None:
        synchronize(pl_module.device)
        self._started = time.perf_counter()

    def on_train_batch_end(self, trainer: L.Trainer, pl_module: L.LightningModule, outputs, batch, batch_idx: int) -> None:
        synchronize(pl_module.device)
        if batch_idx >= self.warmup:
            self.times.append(time.perf_counter() - self._started)

    def median(self) -> float:
        if not self.times:
            raise RuntimeError("no training batch was timed")
        return statistics.median(self.times)


def peak_rss_mb() -> float:
    """Peak resident memory of this process (MiB); its loader workers are not counted."""
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 2**20 if sys.platform == "darwin" else peak / 2**10  # bytes on macOS, KiB on Linux


def matmul_tflops(dtype: torch.dtype, device: torch.device, n: int = 4096, repeats: int = 3) -> float:
    """The device's measured matrix-multiply rate in ``dtype`` (TFLOP/s): the ceiling of a training step."""
    a = torch.randn(n, n, device=device).to(dtype)
    return 2 * n**3 / median_seconds(lambda: a @ a, warmup=1, repeats=repeats, device=device) / 1e12

