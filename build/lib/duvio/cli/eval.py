"""``duvio-eval``: run a checkpoint over whole test sequences under several scenarios, with baselines."""

from __future__ import annotations

import argparse
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import OmegaConf
from torch.utils.tensorboard import SummaryWriter

from duvio.cli import recorded_frames, resolve_device, user_errors
from duvio.config import CONF_DIR, EvalConfig, absolute
from duvio.errors import DataFormatError, read_torch_file
from duvio.evaluation.report import compare, format_metrics
from duvio.evaluation.trajectories import evaluate
from duvio.models.dehazer import load_dehazer
from duvio.scenarios import build_scenario
from duvio.tasks.pose import PoseTask


def run(cfg: EvalConfig, out_dir: Path) -> dict:
    for name in cfg.scenarios:
        build_scenario(name, cfg.severity)  # unknown names fail before any work
    ckpt = absolute(cfg.ckpt_path)
    checkpoint = read_torch_file(ckpt, "checkpoint")  # fails in one line on a bad file, runs no code
    if not isinstance(checkpoint, dict) or "hyper_parameters" not in checkpoint:
        raise DataFormatError(f"{ckpt}: not a duvio-train checkpoint (no hyper_parameters)")
    task = PoseTask.load_from_checkpoint(ckpt, map_location="cpu", weights_only=True)
    if cfg.dehazer_checkpoint:
        own = "its own" if task.dehazer is not None else "none"
        _, task.dehazer = load_dehazer(absolute(cfg.dehazer_checkpoint))
        print(f"the dehazer {cfg.dehazer_checkpoint} stands in front of the encoder (the checkpoint's: {own})")
    frames = task.hparams.get("frames") or {"image_size": list(task.hparams.model["image_size"])}
    data = OmegaConf.merge(cfg.data, recorded_frames(frames, None, cfg.ckpt_path))
    device = resolve_device(cfg.device)
    writer = SummaryWriter(str(out_dir / "tensorboard"))
    try:
        results = evaluate(task, data, list(cfg.scenarios), out_dir, cfg.severity, cfg.seed, device, cfg.bf16, writer,
                           cfg.progress, cfg.carry_state, step=int(checkpoint.get("global_step", 0)),
                           time_symmetric=cfg.time_symmetric)
    finally:
        writer.close()
    print(format_metrics(results))
    print(f"wrote {out_dir / 'metrics.json'} and {out_dir / 'trajectories'}")
    return results


def compare_main(argv: list[str] | None = None) -> int:
    """``duvio-compare A/metrics.json B/metrics.json --names U-VIO DU-VIO``: the models side by side."""
    parser = argparse.ArgumentParser(prog="duvio-compare", description=compare_main.__doc__)
    parser.add_argument("metrics", nargs="+", type=Path, help="metrics.json files of duvio-eval")
    parser.add_argument("--names", nargs="+", help="one label per file (default: the parent folder names)")
    args = parser.parse_args(argv)
    names = args.names or [p.parent.name for p in args.metrics]
    if len(names) != len(args.metrics):
        parser.error("give one name per metrics file")
    missing = [str(p) for p in args.metrics if not p.is_file()]
    if missing:
        parser.error(f"not found: {', '.join(missing)}")
    with user_errors("duvio-compare"):
        print(compare(args.metrics, names))
    return 0


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="eval")
def main(cfg: EvalConfig) -> None:
    with user_errors("duvio-eval"):
        run(cfg, Path(HydraConfig.get().runtime.output_dir))


if __name__ == "__main__":
    main()
