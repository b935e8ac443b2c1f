"""Dehazer evaluation: the generator and the classical baselines on the test sequences' frames or natural photographs."""

from __future__ import annotations

import time
from pathlib import Path

import torch
from torch import nn
from torchmetrics import MeanMetric
from torchvision.utils import save_image
from tqdm import tqdm

from duvio.config import DataConfig, WaterConfig
from duvio.data.datamodule import DehazeDataModule
from duvio.evaluation.classical_dehazers import BASELINES
from duvio.evaluation.metrics_file import write_metrics
from duvio.image_metrics import PIXEL_RANGE, change_correlation, image_metrics
from duvio.models.dehazer import reads_previous_frame
from duvio.visualization import restoration_grid


def _sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


@torch.no_grad()
def evaluate_dehazer(
    generator: nn.Module,
    data: DataConfig,
    scenarios: list[str],
    out_dir: Path,
    severity: float | None = None,
    seed: int = 0,
    test_every: int = 5,
    device: torch.device = torch.device("cpu"),
    progress: bool = True,
    grid_frames: int = 4,
    water: WaterConfig | None = None,
    images: str = "sequences",
) -> dict:
    """PSNR, SSIM, MSE, RMSE (0-255) and latency per frame of every method under every scenario.

    Every ``test_every``-th frame of ``data.test_sequences`` is degraded by each scenario (seeded per
    frame) and restored by the model and by each of :data:`duvio.evaluation.classical_dehazers.BASELINES`.
    The first ``grid_frames`` frames of each scenario are saved as ``frames/<scenario>.png``
    (:func:`duvio.visualization.restoration_grid`): a row per frame, a column per method (model,
    identity, i.e. the degraded frame, the baselines), then the clean frame. ``water``: the
    ``turbid`` scenario's ranges (``None``: the defaults). ``images=natural``: crops of held-out natural
    photographs (:data:`duvio.data.natural.NATURAL_TEST`) instead of the test sequences' frames.

    Returns:
        ``{scenario: {method: {"psnr", "psnr_pooled", "ssim", "mse", "rmse", "pair_corr", "latency_ms"}}}``, also
        in ``metrics.json``; ``pair_corr`` is :func:`duvio.image_metrics.change_correlation` between each
        frame and the next, degraded in one window (one medium, fresh noise), restored one by one (by a
        dehazer that reads the previous frame: the first frame standing for its own predecessor, the next
        with the first before it).
    """
    generator = generator.to(device).eval()
    methods = {"model": generator, **BASELINES}
    results: dict = {}
    for scenario in scenarios:
        module = DehazeDataModule(data, [scenario], severity, seed, test_every=test_every, progress=progress,
                                  stages=("test",), water=water, next_frame=True, test_images=images)
        module.prepare_data()
        module.setup("test")
        metrics = {name: image_metrics().to(device) for name in methods}
        pair_corr = {name: MeanMetric().to(device) for name in methods}
        seconds = dict.fromkeys(methods, 0.0)
        frames = dict.fromkeys(methods, 0)
        for k, raw in enumerate(tqdm(module.test_dataloader(), desc=f"evaluate dehazers ({scenario})", disable=not progress)):
            batch = module.prepare_batch({key: v.to(device) for key, v in raw.items()}, "test")
            shown = {}
            for name, method in methods.items():
                _sync(device)
                started = time.perf_counter()
                restored = method(batch["degraded"])
                _sync(device)
                if k > 0:  # the first batch warms up
                    seconds[name] += time.perf_counter() - started
                    frames[name] += len(restored)
                metrics[name].update(restored.clamp(0, 1) * PIXEL_RANGE, batch["clean"] * PIXEL_RANGE)
                previous = (batch["degraded"],) if reads_previous_frame(method) else ()
                following = method(batch["degraded_next"], *previous).clamp(0, 1)
                pair_corr[name].update(change_correlation(restored.clamp(0, 1), following, batch["clean"], batch["clean_next"]))
                shown[name] = restored
            if k == 0 and grid_frames:
                (out_dir / "frames").mkdir(parents=True, exist_ok=True)
                save_image(restoration_grid([*shown.values(), batch["clean"]], grid_frames), out_dir / "frames" / f"{scenario}.png")
        results[scenario] = {
            name: {
                **{key: float(value) for key, value in metrics[name].compute().items()},
                "pair_corr": float(pair_corr[name].compute()),
                "latency_ms": 1000.0 * seconds[name] / frames[name] if frames[name] else float("nan"),
            }
            for name in methods
        }
    write_metrics(out_dir / "metrics.json", "dehazer", results)
    return results
