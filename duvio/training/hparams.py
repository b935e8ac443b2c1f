"""TensorBoard's HParams tab: the settings that tell runs apart, next to their final metrics.

Open all runs of a sweep at once with ``tensorboard --logdir <sweep dir>``; the HParams tab then has
one row per run (scenario, dehazer, backbone, seed, data settings) and the metrics as columns.
"""

from __future__ import annotations

from pathlib import Path

import lightning as L
from lightning.pytorch.loggers import TensorBoardLogger
from torch.utils.tensorboard.summary import hparams

from duvio.config import ZERO_SHOT_MONITORS, DataConfig, DehazeTrainConfig, TrainConfig
from duvio.data.records import open_source
from duvio.evaluation.trajectories import metric_tag

TEST_KEYS = ("ate_rmse_m", "trans_rmse_m_mean", "rot_rmse_deg_mean", "gt_rpe_trans_m", "gt_rpe_rot_deg")
"""The evaluation's metrics shown in the HParams tab (``_mean``: the mean of the three sub-sequences')."""


def _data_params(data: DataConfig) -> dict:
    return {
        "image_size": "x".join(map(str, data.image_size)),
        "train_sequences": ",".join(map(str, data.train_sequences)),
        "appearance": data.appearance,
        "batch_size": data.batch_size,
    }


def pose_run_params(cfg: TrainConfig, dehazer_spec: dict | None) -> dict:
    """The settings of a ``duvio-train`` run that the HParams tab shows (``dehazer_spec``: the task's, ``None`` for U-VIO)."""
    dehazer = cfg.dehazer.checkpoint
    backbone = dehazer_spec.get("backbone", "-") if dehazer_spec else "-"
    return {
        "model": "DU-VIO" if dehazer else "U-VIO",
        "scenario": cfg.scenario.train,
        "severity": "default" if cfg.scenario.severity is None else cfg.scenario.severity,
        "dehazer": str(Path(dehazer).parent.name or dehazer) if dehazer else "none",
        "backbone": backbone,
        "dehazer_training": f"end to end from {cfg.dehazer.start}" if dehazer and cfg.dehazer.trainable else "frozen",
        "seed": cfg.seed,
        **_data_params(cfg.data),
        "seq_len": cfg.data.seq_len,
        "time_reversal": cfg.data.time_reversal,
        "lr": cfg.optim.lr,
        "max_epochs": cfg.trainer.max_epochs,
        "init_from": cfg.init_from or "none",
    }


def pose_run_metrics(cfg: TrainConfig) -> list[str]:
    """Validation losses, and the test metrics of the model when the run evaluates itself after training."""
    source = open_source(cfg.data)
    tests = [
        metric_tag(source.sequence_name(n), scenario, "model", key)
        for n in cfg.data.test_sequences for scenario in cfg.test_scenarios for key in TEST_KEYS
    ]
    return list(dict.fromkeys([cfg.monitor, "val/loss", "val/trans_mse", "val/rot_mse", *tests]))


def dehazer_run_params(cfg: DehazeTrainConfig) -> dict:
    """The settings of a ``duvio-train-dehazer`` run that the HParams tab shows."""
    d = cfg.dehazer
    return {
        "backbone": d.backbone.name,
        "output": d.output,
        "previous_frame": d.previous_frame,
        "scenarios": ",".join(cfg.scenarios),
        "severity": "default" if cfg.severity is None else cfg.severity,
        "seed": cfg.seed,
        **_data_params(cfg.data),
        "natural_share": cfg.natural_share,
        "adversarial_weight": d.adversarial_weight,
        "l1_weight": d.l1_weight,
        "log_mse_weight": d.log_mse_weight,
        "temporal_weight": d.temporal_weight,
        "pose_feature_weight": d.pose_feature_weight,
        "pose_read_weight": d.pose_read_weight,
        "pose_both_ways": d.pose_both_ways,
        "snow_weight": d.snow_weight,
        "snow_noise": d.snow_noise,
        "lr": d.lr,
        "schedule": d.schedule,
        "max_epochs": cfg.trainer.max_epochs,
    }


def dehazer_run_metrics(cfg: DehazeTrainConfig) -> list[str]:
    """Validation L1, the worst scenario's harm, the PSNR and SSIM per scenario, and with ``zero_shot.checkpoint``
    the pose errors behind the dehazer."""
    zero_shot = ZERO_SHOT_MONITORS if cfg.zero_shot.checkpoint else ()
    return ["val/l1", "val/harm_db", *(f"val/{name}/{key}" for name in cfg.scenarios for key in ("psnr", "ssim")), *zero_shot]


class HParamsSummary(L.Callback):
    """Writes the run's settings and the tags of its metrics to the HParams tab of every TensorBoard logger.

    The columns show each metric's latest value: validation metrics as training logs them, test
    metrics once the evaluation after training has written them (same tags, :func:`metric_tag`).
    The loggers' own hyperparameter summary is off (``default_hp_metric: false``), so there is one.

    Args:
        params: flat ``{name: number, string or bool}``.
        metrics: scalar tags to show as columns.
    """

    def __init__(self, params: dict, metrics: list[str]) -> None:
        self.params = params
        self.metrics = metrics

    def on_fit_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        if trainer.global_rank != 0:
            return
        for logger in trainer.loggers:
            if isinstance(logger, TensorBoardLogger):
                writer = logger.experiment._get_file_writer()  # as Lightning's own log_hyperparams does
                for summary in hparams(self.params, dict.fromkeys(self.metrics, 0.0)):
                    writer.add_summary(summary)
