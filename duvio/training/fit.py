"""One way to run a Lightning fit in a Hydra run dir: loggers and callbacks from config, checkpoints, resume."""

from __future__ import annotations

import logging
from pathlib import Path

import lightning as L
from hydra.utils import instantiate
from lightning.pytorch.callbacks import ModelCheckpoint
from lightning.pytorch.loggers import WandbLogger
from lightning.pytorch.utilities import rank_zero_only
from omegaconf import OmegaConf

from duvio.config import TrainerConfig
from duvio.errors import DataFormatError, read_torch_file, require_extra
from duvio.hardware import auto_precision
from duvio.training.callbacks import DivergenceGuard, RandomState, RunConfigWriter
from duvio.training.checkpoint_io import AtomicCheckpointIO

log = logging.getLogger(__name__)


@rank_zero_only
def info(message: str) -> None:
    """Logs ``message`` once, on the main process only (quiet on the other DDP ranks)."""
    log.info(message)


LAST = "last"
"""``checkpoints/last.ckpt``: the end of the latest epoch, what a rerun of the same command resumes from."""


def trainer_kwargs(config: TrainerConfig) -> dict:
    """Lightning Trainer arguments from the typed config (``devices`` may be a count, ``precision``
    may be ``auto``: :func:`duvio.hardware.auto_precision`)."""
    kwargs = OmegaConf.to_container(config) if OmegaConf.is_config(config) else dict(vars(config))
    devices = str(kwargs["devices"])
    kwargs["devices"] = int(devices) if devices.isdigit() else devices
    if kwargs["precision"] == "auto":
        kwargs["precision"] = auto_precision(kwargs["accelerator"])
    return kwargs


def best_score(checkpoints: ModelCheckpoint) -> float:
    """The best value of the monitored metric (what the entrypoints return to sweepers); NaN if none was logged."""
    score = checkpoints.best_model_score
    return float(score) if score is not None else float("nan")


LOGGER_MODULES = {"WandbLogger": "wandb", "MLFlowLogger": "mlflow"}
"""What the loggers of the ``loggers`` extra import."""


def build_loggers(configs: dict, run_dir: Path) -> list:
    """The ``logger`` group's loggers, each writing under ``run_dir``.

    Raises:
        MissingExtra: a logger of the ``loggers`` extra without its package, before any work.
    """
    for name, config in configs.items():
        module = LOGGER_MODULES.get(str(config.get("_target_", "")).rsplit(".", 1)[-1])
        if module:
            require_extra(module, "loggers", f"logger {name}")
    return [instantiate(c, save_dir=str(run_dir)) for c in configs.values()]


def build_callbacks(configs: dict) -> list[L.Callback]:
    """The ``callbacks`` group's callbacks."""
    return [instantiate(c) for c in configs.values()]


def fit(
    task: L.LightningModule,
    module: L.LightningDataModule,
    cfg,
    run_dir: Path,
    monitor: str,
    resume_from: Path | None = None,
    extra_callbacks: tuple[L.Callback, ...] = (),
) -> ModelCheckpoint:
    """Fits ``task`` with ``cfg.trainer``, ``cfg.logger`` and ``cfg.callbacks`` (and ``extra_callbacks``);
    writes ``config.yaml`` and ``checkpoints/``.

    Resumes from ``resume_from`` if given, else from ``checkpoints/last.ckpt`` when ``cfg.resume``.

    Returns:
        The checkpoint callback (best path and score of ``monitor``, lower is better).
    """
    checkpoints = ModelCheckpoint(
        dirpath=run_dir / "checkpoints",
        filename="epoch{epoch:03d}-" + monitor.replace("/", "_") + "{" + monitor + ":.5f}",
        monitor=monitor,
        auto_insert_metric_name=False,
    )
    # Every epoch, improved or not (Lightning's save_last writes only when a best one is written).
    latest = ModelCheckpoint(dirpath=run_dir / "checkpoints", filename=LAST, enable_version_counter=False)
    trainer = L.Trainer(
        **trainer_kwargs(cfg.trainer),
        logger=build_loggers(cfg.logger, run_dir) or False,
        callbacks=[
            RunConfigWriter(run_dir / "config.yaml", OmegaConf.to_yaml(cfg, resolve=True)),
            DivergenceGuard(monitor),
            RandomState(),
            checkpoints,
            latest,
            *build_callbacks(cfg.callbacks),
            *extra_callbacks,
        ],
        default_root_dir=str(run_dir),
        plugins=[AtomicCheckpointIO()],
    )
    if resume_from is not None:
        read_torch_file(resume_from, "checkpoint to resume from")  # a truncated file fails here, in one line
        resume = resume_from
    else:
        resume = resume_point(run_dir / "checkpoints") if cfg.resume else None
    if resume is not None:
        info(f"resuming from {resume}")
    try:
        trainer.fit(task, datamodule=module, ckpt_path=str(resume) if resume else None, weights_only=True)
    finally:
        finish_runs(trainer.loggers)
    return checkpoints


def finish_runs(loggers: list) -> None:
    """Closes the run of each logger that keeps one open per process (W&B), so that its files are complete
    and the next job of a multirun in the same process gets a run of its own."""
    for logger in loggers:
        if isinstance(logger, WandbLogger):
            logger.experiment.finish()


def resume_point(folder: Path) -> Path | None:
    """``last.ckpt`` of a run's checkpoint folder, or, where it is unreadable, the newest readable
    checkpoint there (said in a warning); ``None`` when there is nothing to resume from."""
    last = folder / f"{LAST}.ckpt"
    if not last.is_file():
        return None
    try:
        read_torch_file(last, "checkpoint to resume from")
        return last
    except DataFormatError as err:
        problem = err
    for candidate in sorted(folder.glob("*.ckpt"), key=lambda p: p.stat().st_mtime, reverse=True):
        if candidate == last:
            continue
        try:
            read_torch_file(candidate, "checkpoint")
        except DataFormatError:
            continue
        log.warning(f"{problem}; resuming from {candidate}, the newest readable checkpoint, instead")
        return candidate
    raise DataFormatError(f"{problem}, and no other checkpoint in {folder} is readable: delete the folder to start afresh")
