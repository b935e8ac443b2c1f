"""Data pipeline throughput: the frame cache built once, then the loader (workers, pinned memory)
and the on-device conversion, resizing and degradation of every batch, without the network."""

from __future__ import annotations

import shutil
import tempfile
import time
from pathlib import Path

import torch
from lightning.fabric.utilities.apply_func import move_data_to_device
from omegaconf import OmegaConf

from duvio.benchmark.timing import synchronize
from duvio.config import DataConfig, ScenarioConfig
from duvio.data.datamodule import PoseDataModule
from duvio.synth.generator import generate_dataset


def small_dataset(folder: Path, frames: int = 200) -> Path:
    """One short synthetic training sequence (h02) when no dataset is given."""
    generate_dataset(folder, [2], seed=0, num_frames=frames, seabed_texels=1024, progress=False)
    return folder


def data_windows_per_s(
    root: str | Path, size: tuple[int, int], batch_size: int, workers: int, batches: int, scenario: str, sequences: list[int],
    device: torch.device,
) -> dict:
    """Windows per second out of the loader and through ``prepare_batch``, and the cache build time."""
    cache_dir = tempfile.mkdtemp(prefix="duvio-bench-cache-")
    try:
        data = OmegaConf.structured(
            DataConfig(root=str(root), cache_dir=cache_dir, image_size=list(size), cache_size=list(size), batch_size=batch_size,
                       num_workers=workers, train_sequences=list(sequences), generate=False)
        )
        module = PoseDataModule(data, ScenarioConfig(train=scenario), progress=False, splits=("train",))
        started = time.perf_counter()
        module.prepare_data()
        module.setup("fit")
        cache_build_s = time.perf_counter() - started
        loader = module.train_dataloader()
        if len(loader) < batches + 1:
            raise ValueError(f"the data part needs {batches + 1} batches of {batch_size} windows; sequences {sequences} of {root} give {len(loader)}")
        iterator = iter(loader)
        module.prepare_batch(move_data_to_device(next(iterator), device), "train")  # workers started
        started = time.perf_counter()
        for _ in range(batches):
            module.prepare_batch(move_data_to_device(next(iterator), device), "train")
        synchronize(device)
        rate = batches * batch_size / (time.perf_counter() - started)
        del iterator, loader  # stops the workers
    finally:
        shutil.rmtree(cache_dir, ignore_errors=True)
    return {"data_windows_per_s": rate, "data_cache_build_s": cache_build_s}
