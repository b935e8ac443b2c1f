"""What a block of work costs the machine (Table IV of the paper): wall and CPU time, CPU use and
peak memory of the process, and on a GPU its power, utilisation, memory and temperature sampled
through NVML (``nvidia-ml-py``, the ``gpu`` extra) while the block runs."""

from __future__ import annotations

import os
import statistics
import threading
import time

import torch

from duvio.benchmark.timing import peak_rss_mb, synchronize


class _NvmlSampler(threading.Thread):
    """Samples one GPU's power (W), utilisation (%), memory used (MiB) and temperature (°C) every ``interval_s``."""

    def __init__(self, index: int, interval_s: float) -> None:
        super().__init__(daemon=True)
        import pynvml

        self.nvml = pynvml
        pynvml.nvmlInit()
        self.handle = pynvml.nvmlDeviceGetHandleByIndex(index)
        self.interval_s = interval_s
        self.samples: list[tuple[float, float, float, float]] = []
        self.stopped = threading.Event()

    def sample(self) -> None:
        nvml, handle = self.nvml, self.handle
        self.samples.append((
            nvml.nvmlDeviceGetPowerUsage(handle) / 1000.0,
            float(nvml.nvmlDeviceGetUtilizationRates(handle).gpu),
            nvml.nvmlDeviceGetMemoryInfo(handle).used / 2**20,
            float(nvml.nvmlDeviceGetTemperature(handle, nvml.NVML_TEMPERATURE_GPU)),
        ))

    def run(self) -> None:
        while not self.stopped.wait(self.interval_s):
            self.sample()

    def stop(self) -> dict[str, float]:
        self.stopped.set()
        self.join()
        self.sample()  # at least one sample, however short the block
        self.nvml.nvmlShutdown()
        power, use, memory, temperature = zip(*self.samples)
        return {"gpu_power_w": statistics.mean(power), "gpu_util_pct": statistics.mean(use),
                "gpu_memory_mb": max(memory), "gpu_temperature_c": max(temperature), "gpu_samples": len(self.samples)}


class ResourceMonitor:
    """Context manager measuring the block it wraps; ``summary`` holds the numbers after it.

    Keys: ``wall_s``, ``cpu_time_s`` (user + system of this process, all threads), ``cpu_use_pct``
    (CPU time over wall time, per available core: 100 = every core busy), ``peak_rss_mb`` (the
    process's peak so far), and on CUDA ``gpu_power_w`` (mean), ``gpu_util_pct`` (mean),
    ``gpu_memory_mb`` (peak, all processes), ``gpu_temperature_c`` (peak), ``gpu_samples``.

    Args:
        device: the device the block runs on (NVML only for ``cuda``).
        interval_s: NVML sampling period.
    """

    def __init__(self, device: torch.device, interval_s: float = 0.05) -> None:
        self.device = device
        self.interval_s = interval_s
        self.summary: dict[str, float] = {}

    def __enter__(self) -> ResourceMonitor:
        self.sampler = _NvmlSampler(self.device.index or 0, self.interval_s) if self.device.type == "cuda" else None
        synchronize(self.device)
        self.started, self.cpu_started = time.perf_counter(), time.process_time()
        if self.sampler is not None:
            self.sampler.start()
        return self

    def __exit__(self, *exc) -> None:
        synchronize(self.device)
        wall, cpu = time.perf_counter() - self.started, time.process_time() - self.cpu_started
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
        self.summary = {"wall_s": wall, "cpu_time_s": cpu, "cpu_use_pct": 100.0 * cpu / wall / cores, "peak_rss_mb": peak_rss_mb()}
        if self.sampler is not None:
            self.summary.update(self.sampler.stop())
