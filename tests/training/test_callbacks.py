"""Training callbacks: what a run shows in TensorBoard."""

import lightning as L
import torch
from omegaconf import OmegaConf
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from duvio.config import DataConfig, ScenarioConfig
from duvio.data.datamodule import PoseDataModule
from duvio.training.callbacks import ScenarioGrid


class _TinyTask(L.LightningModule):
    def __init__(self):
        super().__init__()
        self.layer = torch.nn.Linear(6, 6)

    def training_step(self, batch, batch_idx):
        return ((self.layer(batch["imu"][:, :, 0]) - batch["target"]) ** 2).mean()

    def configure_optimizers(self):
        return torch.optim.SGD(self.parameters(), lr=0.01)


def test_scenario_grid_is_logged_at_the_start_of_a_run(tiny_dataset, tmp_path):
    data = OmegaConf.structured(DataConfig(
        root=str(tiny_dataset[0]), cache_dir=str(tmp_path / "cache"), train_sequences=[1], val_sequences=[7],
        test_sequences=[7], image_size=[64, 32], batch_size=2, num_workers=0, seq_len=4,
    ))
    module = PoseDataModule(data, ScenarioConfig(), progress=False)
    logger = L.pytorch.loggers.TensorBoardLogger(tmp_path / "tb", name="", version="run")
    trainer = L.Trainer(max_steps=1, limit_val_batches=0, logger=logger, callbacks=[ScenarioGrid()],
                        enable_progress_bar=False, enable_checkpointing=False, accelerator="cpu")
    trainer.fit(_TinyTask(), datamodule=module)
    logger.experiment.flush()
    events = EventAccumulator(str(tmp_path / "tb" / "run")).Reload()
    assert ScenarioGrid.TAG in events.Tags()["images"]
