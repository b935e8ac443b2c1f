"""What ``duvio-eval`` and ``duvio-eval-dehazer`` run: a checkpoint file evaluated into a run dir."""

from __future__ import annotations

from pathlib import Path

from omegaconf import OmegaConf
from torch.utils.tensorboard import SummaryWriter

from duvio.config import DehazeEvalConfig, EvalConfig, absolute, check_eval, check_eval_dehazer
from duvio.data.transforms import recorded_frames
from duvio.evaluation.images import evaluate_dehazer
from duvio.evaluation.report import format_dehazer_metrics, format_metrics
from duvio.evaluation.trajectories import evaluate
from duvio.hardware import resolve_device
from duvio.models.dehazer import load_dehazer
from duvio.scenarios import build_scenario
from duvio.synth.on_demand import ensure_splits
from duvio.tasks.pose import PoseTask


def evaluate_checkpoint(cfg: EvalConfig, out_dir: Path) -> dict:
    """A PoseTask checkpoint over the test sequences under ``cfg.scenarios``; prints and returns the metrics."""
    check_eval(cfg)
    for name in cfg.scenarios:
        build_scenario(name, cfg.severity, cfg.water)  # unknown names and bad ranges fail before any work
    ckpt = absolute(cfg.ckpt_path)
    task, checkpoint = PoseTask.from_checkpoint(ckpt)
    if cfg.dehazer_checkpoint:
        own = "its own" if task.dehazer is not None else "none"
        _, task.dehazer = load_dehazer(absolute(cfg.dehazer_checkpoint))
        print(f"the dehazer {cfg.dehazer_checkpoint} stands in front of the encoder (the checkpoint's: {own})")
    data = OmegaConf.merge(cfg.data, recorded_frames(task.frames, None, cfg.ckpt_path))
    ensure_splits(data, ("test",), cfg.progress)
    writer = SummaryWriter(str(out_dir / "tensorboard"))
    try:
        results = evaluate(task, OmegaConf.merge(cfg, {"data": data}), out_dir, writer, step=int(checkpoint.get("global_step", 0)))
    finally:
        writer.close()
    print(format_metrics(results))
    print(f"wrote {out_dir / 'metrics.json'} and {out_dir / 'trajectories'}")
    return results


def evaluate_dehazer_file(cfg: DehazeEvalConfig, out_dir: Path) -> dict:
    """A dehazer file and the classical baselines on the test frames (``cfg.images``); prints and returns the metrics."""
    check_eval_dehazer(cfg)
    for name in cfg.scenarios:
        build_scenario(name, cfg.severity, cfg.water)
    spec, generator = load_dehazer(absolute(cfg.ckpt_path))
    data = OmegaConf.merge(cfg.data, recorded_frames(spec.get("frames"), cfg.image_size, cfg.ckpt_path))
    if cfg.images == "sequences":
        ensure_splits(data, ("test",))
    results = evaluate_dehazer(generator, data, list(cfg.scenarios), out_dir, cfg.severity, cfg.seed, cfg.test_every,
                               resolve_device(cfg.device), water=cfg.water, images=cfg.images)
    print(format_dehazer_metrics(results))
    print(f"wrote {out_dir / 'metrics.json'}")
    return results
