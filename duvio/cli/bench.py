"""``duvio-bench``: measured speed of duvio's pieces on this machine (numbers for the notes)."""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

import torch
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from duvio.cli import user_errors
from duvio.config import CONF_DIR, DataConfig, ScenarioConfig
from duvio.data.aqualoc import SITES, get_site
from duvio.data.cache import FrameCache
from duvio.data.datamodule import PoseDataModule
from duvio.data.sync import load_sequence
from duvio.tasks.pose import PoseTask


def model_preset(name: str, size: tuple[int, int]) -> dict:
    """The ``conf/model/<name>.yaml`` network at ``size``, as ``duvio-train`` composes it."""
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        cfg = compose(config_name="train", overrides=[f"model={name}", f"data.image_size=[{size[0]},{size[1]}]"])
    return OmegaConf.to_container(cfg.model, resolve=True)


def bench_data(root: str, number: int, site: str, size: tuple[int, int] | None) -> dict:
    """Reader and frame-cache timings for one sequence: cold (cache built) and warm (cache reused)."""
    layout = get_site(site)
    started = time.perf_counter()
    sequence = load_sequence(root, number, layout)
    read_s = time.perf_counter() - started
    cache_dir = Path(tempfile.mkdtemp(prefix="duvio-bench-cache-"))
    try:
        cache = FrameCache(cache_dir)
        timings = {}
        for label in ("cold", "warm"):
            started = time.perf_counter()
            frames = cache.load(sequence.images, size, progress=False)
            frames[sequence.frame_rows].sum()  # touch every kept frame
            timings[label] = time.perf_counter() - started
        cache_mb = sum(p.stat().st_size for p in cache_dir.iterdir()) / 2**20
    finally:
        shutil.rmtree(cache_dir)
    return {
        "sequence": sequence.name,
        "frames": sequence.report.frames,
        "resolution": "native" if size is None else f"{size[0]}x{size[1]}",
        "read_and_sync_s": round(read_s, 3),
        "frames_cold_s": round(timings["cold"], 3),
        "frames_warm_s": round(timings["warm"], 3),
        "cache_mib": round(cache_mb, 1),
    }


def _rate(step, items_per_call: int, calls: int, warmup: int = 2) -> float:
    for _ in range(warmup):
        step()
    started = time.perf_counter()
    for _ in range(calls):
        step()
    return items_per_call * calls / (time.perf_counter() - started)


def _pipeline_rate(module: PoseDataModule, batch_size: int, batches: int) -> float:
    loader = iter(module.train_dataloader())

    def pipeline_step() -> None:
        module.prepare_batch(next(loader), "train")

    return _rate(pipeline_step, batch_size, batches)


def bench_pipeline(
    root: str, size: tuple[int, int], cache_size: tuple[int, int] | None, model: str, batch_size: int, workers: int,
    batches: int, scenario: str, sequences: list[int],
) -> dict:
    """Windows per second: the loader plus on-device scenarios, and one training step of the network."""
    data = OmegaConf.structured(
        DataConfig(root=root, cache_dir=tempfile.mkdtemp(prefix="duvio-bench-cache-"), image_size=list(size),
                   cache_size=list(cache_size) if cache_size else None, batch_size=batch_size, num_workers=workers,
                   train_sequences=list(sequences), synthesize_if_missing=False)
    )
    module = PoseDataModule(data, ScenarioConfig(train=scenario), progress=False, splits=("train",))
    module.prepare_data()
    module.setup("fit")
    pipeline = _pipeline_rate(module, batch_size, batches)  # its loader workers are gone on return
    shutil.rmtree(data.cache_dir)
    task = PoseTask(model=model_preset(model, size), lr=1e-4)
    optimizer = task.configure_optimizers()
    seq_len = data.seq_len
    batch = {
        "frames": torch.rand(batch_size, seq_len, 1, size[1], size[0]),
        "imu": torch.randn(batch_size, seq_len - 1, 11, 6),
        "target": torch.zeros(batch_size, seq_len - 1, 6),
        "gyro_rotation": torch.zeros(batch_size, seq_len - 1, 3),
    }

    def training_step() -> None:
        optimizer.zero_grad()
        with torch.autocast("cpu", dtype=torch.bfloat16):
            prediction, _ = task(batch["frames"], batch["imu"], gyro_rotation=batch["gyro_rotation"])
        loss = ((prediction.float() - batch["target"]) ** 2).mean()
        loss.backward()
        optimizer.step()

    training = _rate(training_step, batch_size, max(2, batches // 4), warmup=1)
    return {
        "size": f"{size[0]}x{size[1]}",
        "cache_size": f"{cache_size[0]}x{cache_size[1]}" if cache_size else "native",
        "model": model,
        "scenario": scenario,
        "batch_size": batch_size,
        "workers": workers,
        "pipeline_windows_per_s": round(pipeline, 2),
        "training_windows_per_s": round(training, 2),
        "pipeline_over_training": round(pipeline / training, 1),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="duvio-bench", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    data = commands.add_parser("data", help="reader and frame-cache load times for one sequence")
    data.add_argument("root", help="the Harbor_sites_sequences folder or its parent")
    data.add_argument("--sequence", type=int, default=1)
    data.add_argument("--site", default="harbor", choices=sorted(SITES))
    data.add_argument("--size", type=int, nargs=2, metavar=("W", "H"), help="cache resolution (default: native)")
    pipe = commands.add_parser("pipeline", help="loader + on-device scenarios vs the training step, windows/s")
    pipe.add_argument("root", help="the Harbor_sites_sequences folder or its parent")
    pipe.add_argument("--size", type=int, nargs=2, default=[512, 256], metavar=("W", "H"))
    pipe.add_argument("--cache-size", type=int, nargs=2, metavar=("W", "H"), help="frame cache size (default: --size)")
    pipe.add_argument("--native-cache", action="store_true", help="cache native frames and resize every batch")
    pipe.add_argument("--model", choices=["small", "paper"], default="paper")
    pipe.add_argument("--scenario", default="turbid")
    pipe.add_argument("--batch-size", type=int, default=16)
    pipe.add_argument("--workers", type=int, default=2)
    pipe.add_argument("--batches", type=int, default=8)
    pipe.add_argument("--sequences", type=int, nargs="+", default=[2, 4, 6], help="training sequences to load")
    args = parser.parse_args(argv)
    with user_errors("duvio-bench"):
        if args.command == "data":
            result = bench_data(args.root, args.sequence, args.site, tuple(args.size) if args.size else None)
        else:
            cache_size = None if args.native_cache else tuple(args.cache_size or args.size)
            result = bench_pipeline(
                args.root, tuple(args.size), cache_size, args.model, args.batch_size, args.workers, args.batches, args.scenario,
                args.sequences,
            )
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
