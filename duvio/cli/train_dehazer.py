"""``duvio-train-dehazer``: train the GAN dehazer; writes ``dehazer.pt`` for DU-VIO."""

from __future__ import annotations

import sys
from pathlib import Path

import hydra
import lightning as L
from hydra.core.hydra_config import HydraConfig
from lightning.pytorch.callbacks import ModelCheckpoint
from lightning.pytorch.loggers import TensorBoardLogger
from omegaconf import OmegaConf

from duvio.atomic import write_text_atomic
from duvio.callbacks import ScenarioGrid
from duvio.cli.train import trainer_kwargs
from duvio.config import DEHAZE_CONF_DIR, DehazeTrainConfig
from duvio.data.aqualoc import DataFormatError
from duvio.data.datamodule import DehazeDataModule
from duvio.models.dehazer import read_dehazer, save_dehazer
from duvio.scenarios import build_scenario
from duvio.tasks.dehaze import DehazeGAN

DEHAZER_FILE = "dehazer.pt"


def build_gan(cfg: DehazeTrainConfig) -> DehazeGAN:
    """The DehazeGAN of a config (the backbone's weights loaded when asked)."""
    d = cfg.dehazer
    generator = {
        "backbone": d.backbone.name,
        "in_channels": 1,
        "pretrained": d.backbone.pretrained,
        "weights_path": d.backbone.weights_path,
        "decoder_channels": list(d.decoder_channels),
    }
    return DehazeGAN(
        generator=generator,
        conditional=d.conditional,
        disc_width=d.disc_width,
        l1_weight=d.l1_weight,
        perceptual_weight=d.perceptual_weight,
        perceptual_weights_path=d.perceptual_weights_path,
        lr=d.lr,
        betas=tuple(d.betas),
        scenarios=tuple(cfg.scenarios),
    )


def train_dehazer(cfg: DehazeTrainConfig, run_dir: Path) -> float:
    """Trains; writes ``dehazer.pt`` (the best generator) and returns its validation L1."""
    for name in cfg.scenarios:
        build_scenario(name, cfg.severity)
    L.seed_everything(cfg.seed, workers=True)
    module = DehazeDataModule(cfg.data, list(cfg.scenarios), cfg.severity, cfg.seed, cfg.train_fraction, cfg.gap_frames)
    gan = build_gan(cfg)
    write_text_atomic(run_dir / "config.yaml", OmegaConf.to_yaml(cfg, resolve=True))
    checkpoints = ModelCheckpoint(
        dirpath=run_dir / "checkpoints", filename="epoch{epoch:03d}-l1{val/l1:.4f}", monitor="val/l1",
        save_last=True, auto_insert_metric_name=False,
    )
    logger = TensorBoardLogger(save_dir=str(run_dir), name="tensorboard", version="")
    trainer = L.Trainer(
        **trainer_kwargs(cfg.trainer), logger=logger, callbacks=[checkpoints, ScenarioGrid(cfg.severity, cfg.seed)],
        default_root_dir=str(run_dir),
    )
    last = run_dir / "checkpoints" / "last.ckpt"
    trainer.fit(gan, datamodule=module, ckpt_path=str(last) if cfg.resume and last.is_file() else None)
    best = checkpoints.best_model_path or str(last)
    spec, state = read_dehazer(best)
    generator = gan.generator
    generator.load_state_dict(state)
    save_dehazer(run_dir / DEHAZER_FILE, spec, generator)
    score = checkpoints.best_model_score
    print(f"wrote {run_dir / DEHAZER_FILE} (from {best}); use it with duvio-train dehazer.checkpoint={run_dir / DEHAZER_FILE}")
    return float(score) if score is not None else float("nan")


@hydra.main(version_base="1.3", config_path=DEHAZE_CONF_DIR, config_name="train_dehazer")
def main(cfg: DehazeTrainConfig) -> float:
    try:
        return train_dehazer(cfg, Path(HydraConfig.get().runtime.output_dir))
    except (DataFormatError, FileNotFoundError, ValueError, KeyError, RuntimeError) as err:
        sys.exit(f"duvio-train-dehazer: error: {err}")


if __name__ == "__main__":
    main()
