"""Streaming latency and its cost to the machine: one frame in, pose out, through :class:`duvio.streaming.StreamingVIO` with a
randomly initialised network (U-VIO, or DU-VIO with a dehazer backbone), frames at 20 Hz and IMU
samples at 200 Hz."""

from __future__ import annotations

import statistics

import numpy as np
import torch

from duvio.benchmark.resources import ResourceMonitor
from duvio.config import compose_command
from duvio.data.aqualoc import HARBOR_CALIBRATION
from duvio.models.dehazer import build_dehazer, frozen
from duvio.streaming import StreamingVIO
from duvio.tasks.pose import PoseTask

FRAME_PERIOD_NS = 50_000_000
IMU_PERIOD_NS = 5_000_000


def stream_frames(
    overrides: list[str], backbone: str | None, frames: int, warmup: int, device: torch.device, bf16: bool, seed: int = 0
) -> tuple[list[float], dict]:
    """Streams ``frames`` random frames (``backbone`` puts a dehazer in front) -> (milliseconds per
    frame after ``warmup`` + 1 frames, :class:`~duvio.benchmark.resources.ResourceMonitor` summary of those frames)."""
    if frames <= warmup + 1:
        raise ValueError(f"stream {frames} frames: more than warmup + 1 = {warmup + 1} are needed")
    cfg = compose_command("train", overrides)
    torch.manual_seed(seed)
    task = PoseTask.from_config(cfg)
    if backbone is not None:
        task.dehazer = frozen(build_dehazer({"name": "generator", "backbone": backbone, "in_channels": 1}))
    stream = StreamingVIO(task, HARBOR_CALIBRATION, device=str(device), bf16=bf16)
    width, height = cfg.data.image_size
    generator = np.random.default_rng(seed)
    imu_ns = 0

    def feed(k: int) -> list[float]:
        nonlocal imu_ns
        steps = stream.add_frame(k * FRAME_PERIOD_NS, generator.integers(0, 256, (height, width), dtype=np.uint8))
        while not steps:  # the IMU reaches the frame (the camera-IMU time shift included)
            steps = stream.add_imu(imu_ns, 0.01 * generator.standard_normal(3), np.array([0.0, 0.0, 9.81]))
            imu_ns += IMU_PERIOD_NS
        return [s.latency_ms for s in steps]

    for k in range(warmup + 1):
        feed(k)
    with ResourceMonitor(device) as monitor:
        latencies = [ms for k in range(warmup + 1, frames) for ms in feed(k)]
    return latencies, monitor.summary


def stream_latency_ms(
    overrides: list[str], backbone: str | None, frames: int, warmup: int, device: torch.device, bf16: bool, seed: int = 0
) -> float:
    """Median milliseconds per frame after ``warmup`` frames; ``backbone`` puts a dehazer in front."""
    return statistics.median(stream_frames(overrides, backbone, frames, warmup, device, bf16, seed)[0])
