"""``duvio-train``: train the pose network (U-VIO, or DU-VIO with ``dehazer.checkpoint=FILE``)."""

from __future__ import annotations

from pathlib import Path

import hydra
import lightning as L
from hydra.core.hydra_config import HydraConfig
from lightning.pytorch.utilities import rank_zero_only
from omegaconf import OmegaConf

from duvio.cli import user_errors
from duvio.cli.eval import run as run_eval
from duvio.config import CONF_DIR, EvalConfig, TrainConfig, absolute, check_train
from duvio.data.datamodule import PoseDataModule
from duvio.data.transforms import frame_sizes
from duvio.errors import DataFormatError, read_torch_file
from duvio.models.dehazer import load_dehazer
from duvio.scenarios import build_scenario
from duvio.tasks.pose import PoseTask
from duvio.training.fit import best_score, fit, info
from duvio.training.hparams import HParamsSummary, pose_run_metrics, pose_run_params


def build_task(cfg: TrainConfig) -> PoseTask:
    """The PoseTask of a config, with the dehazer's weights loaded when one is given."""
    if cfg.require_dehazer and not cfg.dehazer.checkpoint:
        raise ValueError("this preset trains DU-VIO: pass dehazer.checkpoint=FILE (a duvio-train-dehazer output)")
    spec, dehazer = load_dehazer(absolute(cfg.dehazer.checkpoint)) if cfg.dehazer.checkpoint else (None, None)
    task = PoseTask(
        model=OmegaConf.to_container(cfg.model, resolve=True),
        lr=cfg.optim.lr,
        betas=tuple(cfg.optim.betas),
        weight_decay=cfg.optim.weight_decay,
        alpha=cfg.optim.alpha,
        dehazer=spec,
        schedule=cfg.optim.schedule,
        final_lr_ratio=cfg.optim.final_lr_ratio,
        frames=frame_sizes(cfg.data),
        target=cfg.optim.target,
    )
    if dehazer is not None:
        task.dehazer.load_state_dict(dehazer.state_dict())
    if cfg.init_from:
        load_weights(task, absolute(cfg.init_from))
    return task


def load_weights(task: PoseTask, path: Path) -> None:
    """Starts ``task`` from the network weights of another run's checkpoint (nothing else of it)."""
    checkpoint = read_torch_file(path, "init_from checkpoint")
    if not isinstance(checkpoint, dict) or not isinstance(checkpoint.get("state_dict"), dict):
        raise DataFormatError(f"{path}: not a Lightning checkpoint (no state_dict)")
    state = checkpoint["state_dict"]
    weights = {k: v for k, v in state.items() if k.startswith("net.")}
    own = task.state_dict()
    mismatched = [k for k, v in weights.items() if k not in own or own[k].shape != v.shape]
    if mismatched or not weights:
        raise ValueError(f"{path}: its network does not match this config's model (first mismatch: {(mismatched or ['no net.* weights'])[0]})")
    task.load_state_dict(weights, strict=False)
    info(f"started from the weights of {path} (optimiser and schedule start afresh)")


def train(cfg: TrainConfig, run_dir: Path) -> float:
    """Trains and returns the best validation loss (the value a Hydra sweeper optimises)."""
    check_train(cfg)
    for name in cfg.test_scenarios:
        build_scenario(name, cfg.scenario.severity)  # an unknown name fails before training
    L.seed_everything(cfg.seed, workers=True)
    module = PoseDataModule(cfg.data, cfg.scenario)
    task = build_task(cfg)
    summary = HParamsSummary(pose_run_params(cfg, task.hparams.dehazer), pose_run_metrics(cfg))
    checkpoints = fit(task, module, cfg, run_dir, cfg.monitor, absolute(cfg.ckpt_path) if cfg.ckpt_path else None, (summary,))
    best = best_score(checkpoints)
    info(f"checkpoints in {run_dir / 'checkpoints'} (best {cfg.monitor} {best:.6f})")
    if cfg.test_scenarios and rank_zero_only.rank == 0:
        chosen = checkpoints.best_model_path or str(run_dir / "checkpoints" / "last.ckpt")
        info(f"evaluating {chosen} under {list(cfg.test_scenarios)}")
        evaluation = EvalConfig(ckpt_path=chosen, data=cfg.data, scenarios=list(cfg.test_scenarios),
                                severity=cfg.scenario.severity, seed=cfg.scenario.seed, progress=False)
        run_eval(OmegaConf.structured(evaluation), run_dir)
    return best


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="train")
def main(cfg: TrainConfig) -> float:
    with user_errors("duvio-train"):
        return train(cfg, Path(HydraConfig.get().runtime.output_dir))


if __name__ == "__main__":
    main()
