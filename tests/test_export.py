"""Degraded copies in the AQUALOC layout, the scenario preview, and the TensorBoard grid."""

import hashlib

import lightning as L
import numpy as np
import torch
from omegaconf import OmegaConf
from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

from duvio.cli import data as data_cli
from duvio.config import DataConfig, ScenarioConfig
from duvio.data.cache import decode_frame
from duvio.data.datamodule import PoseDataModule
from duvio.data.export import export_degraded
from duvio.data.sync import load_sequence
from duvio.training.callbacks import ScenarioGrid


def _frames_digest(root) -> str:
    sequence = load_sequence(root, 7)
    return hashlib.sha1(b"".join(p.read_bytes() for p in sequence.images.paths())).hexdigest()


def test_degraded_copy_reads_back_with_the_same_timing_and_poses(tiny_dataset, tmp_path):
    root, _ = tiny_dataset
    target = export_degraded(root, 7, tmp_path / "a", "turbid", seed=1, window=11, progress=False)
    original, copy = load_sequence(root, 7), load_sequence(target, 7)
    np.testing.assert_array_equal(copy.timestamps_ns, original.timestamps_ns)
    np.testing.assert_allclose(copy.poses, original.poses)
    np.testing.assert_allclose(copy.imu, original.imu)
    clean = decode_frame(original.images.paths()[3], None).astype(float)
    degraded = decode_frame(copy.images.paths()[3], None).astype(float)
    assert clean.shape == degraded.shape and np.abs(clean - degraded).mean() > 3
    again = export_degraded(root, 7, tmp_path / "b", "turbid", seed=1, window=11, progress=False)
    assert _frames_digest(again) == _frames_digest(target)


def test_preview_writes_a_png(tiny_dataset, tmp_path):
    out = tmp_path / "preview.png"
    assert data_cli.main(["preview", str(tiny_dataset[0]), "--sequence", "1", "--size", "128", "64", "--out", str(out)]) == 0
    image = decode_frame(out, None)
    assert image.shape == (24 + 3 * 64, 3 * 128)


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
