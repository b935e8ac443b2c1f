"""Lightning callbacks: what a run shows in TensorBoard, whole-sequence validation, and the stop on divergence."""

from __future__ import annotations

import math
import random
from pathlib import Path

import lightning as L
import numpy as np
import torch
from lightning.pytorch.loggers import TensorBoardLogger
from lightning.pytorch.utilities import rank_zero_only
from omegaconf import OmegaConf

from duvio.config import ZERO_SHOT_MONITORS, ScenarioConfig
from duvio.data.datamodule import PoseDataModule
from duvio.data.transforms import to_network_input
from duvio.errors import write_text_atomic
from duvio.evaluation.metrics import trajectory_metrics
from duvio.evaluation.trajectories import predict
from duvio.visualization import scenario_grid


class ScenarioGrid(L.Callback):
    """Logs clean | distortion | turbid frames of the first training window at the start of a run.

    Args:
        severity: severity of the shown scenarios (``None``: defaults).
        seed: seeds the shown degradations.
    """

    TAG = "scenarios/clean_distortion_turbid"

    def __init__(self, severity: float | None = None, seed: int = 0) -> None:
        self.severity = severity
        self.seed = seed

    def on_fit_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        module = trainer.datamodule
        if module is None or "train" not in module.datasets or not len(module.datasets["train"]):
            return
        item = module.datasets["train"][0]
        frames = item["frames"] if "frames" in item else item["frame"][None]
        grid = scenario_grid(to_network_input(frames, module.image_size), severity=self.severity, seed=self.seed)
        for logger in trainer.loggers:
            if isinstance(logger, TensorBoardLogger):
                logger.experiment.add_image(self.TAG, grid, global_step=0)


class RandomState(L.Callback):
    """Keeps the global random generators (torch, CUDA, NumPy, Python) in every checkpoint and puts
    them back on resume, so that a resumed run draws the dropout, degradations and augmentations an
    uninterrupted run would. Stored as tensors and plain numbers (loadable with ``weights_only``)."""

    def state_dict(self) -> dict:
        _, keys, pos, has_gauss, cached = np.random.get_state()
        state = {
            "torch": torch.get_rng_state(),
            "numpy": {"keys": torch.from_numpy(keys.astype(np.int64)), "pos": int(pos), "has_gauss": int(has_gauss), "cached": float(cached)},
            "python": random.getstate(),
        }
        if torch.cuda.is_available():
            state["cuda"] = torch.cuda.get_rng_state_all()
        return state

    def load_state_dict(self, state_dict: dict) -> None:
        torch.set_rng_state(state_dict["torch"])
        numpy = state_dict["numpy"]
        np.random.set_state(("MT19937", numpy["keys"].numpy().astype(np.uint32), numpy["pos"], numpy["has_gauss"], numpy["cached"]))
        random.setstate(state_dict["python"])
        if "cuda" in state_dict and torch.cuda.is_available():
            torch.cuda.set_rng_state_all(state_dict["cuda"])


class RunConfigWriter(L.Callback):
    """Writes the run's resolved config once its data is ready, so that a run that fails before
    training (bad data, bad values) leaves an earlier run's ``config.yaml`` as it was.

    Args:
        path: where to write.
        text: the resolved config as YAML.
    """

    def __init__(self, path: Path, text: str) -> None:
        self.path = path
        self.text = text

    @rank_zero_only
    def on_fit_start(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        write_text_atomic(self.path, self.text)


class TrainingDiverged(ValueError):
    """A loss, gradient or validation metric became NaN or infinite."""


def describe_batch(batch: dict, names: list[str] | None, items: int = 3) -> str:
    """``h03 rows 120-130, h05 rows 40-50, ...``: where a batch's first items come from.

    Args:
        batch: a pose batch (``sequence``, ``start``, ``frames``) or a dehazer batch (``sequence``, ``row``).
        names: sequence names by index (``None``: the indices).
        items: how many items to name.
    """
    sequences = [int(s) for s in batch.get("sequence", [])]
    starts = [int(s) for s in batch.get("start", batch.get("row", []))]
    length = batch["frames"].shape[1] - 1 if "frames" in batch else 0
    parts = [
        f"{names[s] if names else s} rows {start}" + (f"-{start + length}" if length else "")
        for s, start in zip(sequences[:items], starts[:items])
    ]
    return ", ".join(parts) + (f" and {len(sequences) - items} more" if len(sequences) > items else "")


class DivergenceGuard(L.Callback):
    """Stops training at the first non-finite loss, gradient or validation metric, before any later
    checkpoint is written (the last good one stays), naming the step and the batch.

    Args:
        monitor: the validation metric checked at the end of each validation run.
    """

    def __init__(self, monitor: str) -> None:
        self.monitor = monitor
        self.batch: dict = {}

    def on_train_batch_start(self, trainer: L.Trainer, pl_module: L.LightningModule, batch: dict, batch_idx: int) -> None:
        self.batch = batch

    def _stop(self, trainer: L.Trainer, what: str) -> None:
        dataset = trainer.datamodule.datasets.get("train") if trainer.datamodule is not None else None
        where = describe_batch(self.batch, getattr(dataset, "names", None))
        raise TrainingDiverged(
            f"training diverged at step {trainer.global_step} (epoch {trainer.current_epoch}): {what} on the batch of "
            f"{where}; no checkpoint was written after it. Lower optim.lr or set trainer.gradient_clip_val "
            "(trainer.detect_anomaly=true finds the operation)"
        )

    def on_before_optimizer_step(self, trainer: L.Trainer, pl_module: L.LightningModule, optimizer) -> None:
        grads = [p.grad for group in optimizer.param_groups for p in group["params"] if p.grad is not None]
        if grads and not torch.isfinite(torch.nn.utils.get_total_norm(grads)):
            self._stop(trainer, "non-finite gradient")

    def on_train_batch_end(self, trainer: L.Trainer, pl_module: L.LightningModule, outputs, batch: dict, batch_idx: int) -> None:
        loss = outputs.get("loss") if isinstance(outputs, dict) else outputs
        if isinstance(loss, torch.Tensor) and not bool(torch.isfinite(loss).all()):
            self._stop(trainer, f"loss {float(loss)}")

    def on_validation_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        value = trainer.callback_metrics.get(self.monitor)
        if value is not None and not math.isfinite(float(value)):
            raise TrainingDiverged(
                f"validation diverged after step {trainer.global_step} (epoch {trainer.current_epoch}): "
                f"{self.monitor} is {float(value)}; no checkpoint was written after it. Lower optim.lr"
            )


class SequenceValidation(L.Callback):
    """Every ``every_n_epochs``, runs the whole validation sequences as ``duvio-eval`` does (window
    after window, LSTM state carried, under the validation scenario) and logs their mean
    ``val/ate_m`` and ``val/trans_rmse_m`` (mean of the thirds), so that ``monitor=val/ate_m``
    keeps the checkpoint with the lowest trajectory error rather than the lowest window loss.

    Args:
        every_n_epochs: how often (an epoch without it logs nothing, and the checkpoint waits).
    """

    KEYS = ("val/ate_m", "val/trans_rmse_m")

    def __init__(self, every_n_epochs: int = 1) -> None:
        if every_n_epochs < 1:
            raise ValueError(f"every_n_epochs must be >= 1, got {every_n_epochs}")
        self.every_n_epochs = every_n_epochs
        self.module = None

    def _sequences(self, trainer: L.Trainer):
        """The validation sequences as an evaluation datamodule (built once)."""
        if self.module is None:
            source = trainer.datamodule
            data = OmegaConf.merge(source.data, {"test_sequences": list(source.data.val_sequences)})
            scenario = source.scenario_config
            evaluation = ScenarioConfig(test=scenario.val, severity=scenario.severity, seed=scenario.seed)
            self.module = PoseDataModule.test_split(data, OmegaConf.structured(evaluation), progress=False)
        return self.module

    def on_validation_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        if trainer.sanity_checking or (trainer.current_epoch + 1) % self.every_n_epochs:
            return
        log_sequence_errors(pl_module, pl_module, self._sequences(trainer), "bf16" in str(trainer.precision), self.KEYS)


def sequence_errors(task, module: PoseDataModule, device: torch.device, bf16: bool) -> np.ndarray:
    """Runs ``task`` over ``module``'s test sequences as ``duvio-eval`` does.

    Returns:
        Per sequence its ATE and translation RMSE (mean of the thirds), in metres. Shape: ``(S, 2)``.
    """
    scores = []
    for index, sequence in enumerate(module.store.load(list(module.data.test_sequences))):
        relative = predict(task, module, index, device, bf16, runs={"model": "both"})["model"]
        metrics = trajectory_metrics(relative, sequence.poses, np.flatnonzero(sequence.has_groundtruth))
        scores.append((metrics["ate_rmse_m"], float(np.mean(metrics["trans_rmse_m"]))))
    return np.asarray(scores)


def log_sequence_errors(logging: L.LightningModule, task, module: PoseDataModule, bf16: bool, keys: tuple[str, str]) -> None:
    """Logs on ``logging`` under ``keys`` the mean ATE and translation RMSE of :func:`sequence_errors`."""
    ate, trans = sequence_errors(task, module, logging.device, bf16).mean(axis=0)
    logging.log(keys[0], float(ate), sync_dist=True)
    logging.log(keys[1], float(trans), sync_dist=True)


class ZeroShotPoseValidation(L.Callback):
    """After each validation of a dehazer, a clean-trained pose network runs over whole sequences with
    that dehazer in front, as ``duvio-eval dehazer_checkpoint=...`` runs it, once per water, and logs
    :data:`~duvio.config.ZERO_SHOT_MONITORS`: the mean ATE and translation RMSE over waters and
    sequences, and the mean ratio of that RMSE to the raw frames' (the same network without a dehazer,
    measured once), which weighs every water alike. Per water it also logs
    ``val/zero_shot_trans_ratio/severity_S``. ``monitor`` may then keep the dehazer that helps odometry
    most, with PSNR and L1 logged beside.

    Args:
        task: the pose network (its own dehazer, if any, is replaced).
        data: the data config whose ``test_sequences`` it runs (frames as ``task`` was trained).
        scenarios: the waters it meets: scenario, severity and degradation seed (``ScenarioConfig.test``).
        water: the ``turbid`` ranges.
    """

    def __init__(self, task, data, scenarios: list[ScenarioConfig], water) -> None:
        if not scenarios:
            raise ValueError("ZeroShotPoseValidation needs at least one scenario to meet")
        self.task, self.data, self.scenarios, self.water = task.eval(), data, scenarios, water
        self.modules: list[PoseDataModule] | None = None
        self.raw: list[np.ndarray] | None = None

    def _errors(self, dehazer, device: torch.device, bf16: bool) -> list[np.ndarray]:
        self.task.dehazer = dehazer
        return [sequence_errors(self.task, module, device, bf16) for module in self.modules]

    def on_validation_epoch_end(self, trainer: L.Trainer, pl_module: L.LightningModule) -> None:
        if trainer.sanity_checking:
            return
        if self.modules is None:
            self.modules = [PoseDataModule.test_split(self.data, OmegaConf.structured(scenario), progress=False, water=self.water)
                            for scenario in self.scenarios]
        self.task.to(pl_module.device)
        bf16 = "bf16" in str(trainer.precision)
        if self.raw is None:
            self.raw = self._errors(None, pl_module.device, bf16)
        errors = self._errors(pl_module.generator, pl_module.device, bf16)  # the dehazer as this validation found it (eval mode)
        ratios = [float(np.mean(dehazed[:, 1] / raw[:, 1])) for dehazed, raw in zip(errors, self.raw)]
        ate, trans = np.concatenate(errors).mean(axis=0)
        for key, value in zip(ZERO_SHOT_MONITORS, (ate, trans, np.mean(ratios))):
            pl_module.log(key, float(value), sync_dist=True)
        for scenario, ratio in zip(self.scenarios, ratios):
            severity = "default" if scenario.severity is None else f"{scenario.severity:g}"
            pl_module.log(f"val/zero_shot_trans_ratio/severity_{severity}", ratio, sync_dist=True)
