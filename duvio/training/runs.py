"""What ``duvio-train`` and ``duvio-train-dehazer`` run: a config trained into a run dir."""

from __future__ import annotations

import copy
from pathlib import Path

import lightning as L
from lightning.pytorch.utilities import rank_zero_only
from omegaconf import OmegaConf

from duvio.config import (
    POSE_TERMS,
    DehazeTrainConfig,
    EvalConfig,
    ScenarioConfig,
    TrainConfig,
    absolute,
    check_train,
    check_train_dehazer,
)
from duvio.data.datamodule import DehazeDataModule, PoseDataModule
from duvio.data.transforms import recorded_frames
from duvio.evaluation.runs import evaluate_checkpoint
from duvio.models.dehazer import read_dehazer, save_dehazer
from duvio.scenarios import build_scenario
from duvio.synth.on_demand import ensure_splits
from duvio.tasks.dehaze import DehazeGAN
from duvio.tasks.pose import PoseTask
from duvio.training.callbacks import ZeroShotPoseValidation
from duvio.training.fit import best_score, fit, info
from duvio.training.hparams import (
    HParamsSummary,
    dehazer_run_metrics,
    dehazer_run_params,
    pose_run_metrics,
    pose_run_params,
)

DEHAZER_FILE = "dehazer.pt"


def train_pose(cfg: TrainConfig, run_dir: Path) -> float:
    """Trains the pose network and returns the best ``cfg.monitor`` (the value a Hydra sweeper optimises)."""
    check_train(cfg)
    for name in cfg.test_scenarios:
        build_scenario(name, cfg.scenario.severity, cfg.water)  # an unknown name or bad range fails before training
    L.seed_everything(cfg.seed, workers=True)
    task = PoseTask.from_config(cfg)  # a missing dehazer or init_from file fails before any data is generated
    ensure_splits(cfg.data, ("train", "val", "test"))  # what the data module requires, test included
    module = PoseDataModule(cfg.data, cfg.scenario, water=cfg.water, keep_clean=cfg.dehazer.trainable, seed=cfg.seed)
    summary = HParamsSummary(pose_run_params(cfg, task.hparams.dehazer), pose_run_metrics(cfg))
    checkpoints = fit(task, module, cfg, run_dir, cfg.monitor, absolute(cfg.ckpt_path) if cfg.ckpt_path else None, (summary,))
    best = best_score(checkpoints)
    info(f"checkpoints in {run_dir / 'checkpoints'} (best {cfg.monitor} {best:.6f})")
    if cfg.test_scenarios and rank_zero_only.rank == 0:
        chosen = checkpoints.best_model_path or str(run_dir / "checkpoints" / "last.ckpt")
        info(f"evaluating {chosen} under {list(cfg.test_scenarios)}")
        evaluation = EvalConfig(ckpt_path=chosen, data=cfg.data, scenarios=list(cfg.test_scenarios),
                                severity=cfg.scenario.severity, seed=cfg.scenario.seed, progress=False, water=cfg.water)
        evaluate_checkpoint(OmegaConf.structured(evaluation), run_dir)
    return best


def train_dehazer(cfg: DehazeTrainConfig, run_dir: Path) -> float:
    """Trains the dehazer; writes ``dehazer.pt`` (the best generator) and returns its validation L1."""
    check_train_dehazer(cfg)
    for name in cfg.scenarios:
        build_scenario(name, cfg.severity, cfg.water)
    L.seed_everything(cfg.seed, workers=True)
    gan = DehazeGAN.from_config(cfg)
    callbacks = (HParamsSummary(dehazer_run_params(cfg), dehazer_run_metrics(cfg)),)
    if cfg.zero_shot.checkpoint:
        pose = zero_shot_validation(cfg)
        callbacks += (pose,)
        if any(getattr(cfg.dehazer, key) > 0 for key in POSE_TERMS):
            gan.set_pose_network(copy.deepcopy(pose.task.net))
    ensure_splits(cfg.data, ("train", "val", "test"))
    pairs = cfg.dehazer.previous_frame or any(getattr(cfg.dehazer, key) > 0 for key in ("temporal_weight", *POSE_TERMS))
    module = DehazeDataModule(cfg.data, list(cfg.scenarios), cfg.severity, cfg.seed, cfg.train_fraction, cfg.gap_frames,
                              water=cfg.water, next_frame=pairs, severity_range=cfg.severity_range,
                              natural_share=cfg.natural_share, snow_share=cfg.dehazer.snow_weight > 0,
                              share_noise=cfg.dehazer.snow_noise)
    checkpoints = fit(gan, module, cfg, run_dir, cfg.monitor, extra_callbacks=callbacks)
    best = checkpoints.best_model_path
    if not best:
        info(f"no checkpoint was written (trainer.fast_dev_run?), so no {DEHAZER_FILE}")
        return best_score(checkpoints)
    spec, state = read_dehazer(best)
    generator = gan.generator
    generator.load_state_dict(state)
    save_dehazer(run_dir / DEHAZER_FILE, spec, generator)
    info(f"wrote {run_dir / DEHAZER_FILE} (from {best}); use it with duvio-train dehazer.checkpoint={run_dir / DEHAZER_FILE}")
    return best_score(checkpoints)


def zero_shot_validation(cfg: DehazeTrainConfig) -> ZeroShotPoseValidation:
    """The pose network of ``cfg.zero_shot`` over ``data.val_sequences`` behind the dehazer, at each of
    ``zero_shot.severities``; refuses one that sees frames of another size than the dehazer makes, before
    any data is read."""
    severities = [cfg.severity] if cfg.zero_shot.severities is None else list(cfg.zero_shot.severities)
    for severity in severities:
        build_scenario(cfg.zero_shot.scenario, severity, cfg.water)
    path = absolute(cfg.zero_shot.checkpoint)
    task, _ = PoseTask.from_checkpoint(path)
    frames = recorded_frames(task.frames, None, str(path))
    if list(frames.get("image_size", cfg.data.image_size)) != list(cfg.data.image_size):
        raise ValueError(f"zero_shot.checkpoint={path} sees {list(frames['image_size'])} frames; the dehazer makes "
                         f"data.image_size={list(cfg.data.image_size)}")
    data = OmegaConf.merge(cfg.data, frames, {"test_sequences": list(cfg.data.val_sequences)})
    scenarios = [ScenarioConfig(test=cfg.zero_shot.scenario, severity=severity, seed=cfg.seed) for severity in severities]
    return ZeroShotPoseValidation(task, data, scenarios, cfg.water)
