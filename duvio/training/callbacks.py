"""Lightning callbacks: what a run shows in TensorBoard."""

from __future__ import annotations

import lightning as L
from lightning.pytorch.loggers import TensorBoardLogger

from duvio.data.transforms import to_network_input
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
