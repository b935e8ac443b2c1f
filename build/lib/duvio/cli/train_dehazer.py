"""``duvio-train-dehazer``: train the GAN dehazer; writes ``dehazer.pt`` for DU-VIO."""

from __future__ import annotations

from pathlib import Path

import hydra
import lightning as L
from hydra.core.hydra_config import HydraConfig

from duvio.cli import user_errors
from duvio.config import CONF_DIR, DehazeTrainConfig, check_train_dehazer
from duvio.data.datamodule import DehazeDataModule
from duvio.data.transforms import frame_sizes
from duvio.models.dehazer import read_dehazer, save_dehazer
from duvio.scenarios import build_scenario
from duvio.tasks.dehaze import DehazeGAN
from duvio.training.fit import best_score, fit, info
from duvio.training.hparams import (
    HParamsSummary,
    dehazer_run_metrics,
    dehazer_run_params,
)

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
        "output": d.output,
    }
    return DehazeGAN(
        generator=generator,
        frames=frame_sizes(cfg.data),
        conditional=d.conditional,
        disc_width=d.disc_width,
        adversarial_weight=d.adversarial_weight,
        l1_weight=d.l1_weight,
        log_mse_weight=d.log_mse_weight,
        perceptual_weight=d.perceptual_weight,
        perceptual_weights_path=d.perceptual_weights_path,
        lr=d.lr,
        betas=tuple(d.betas),
        schedule=d.schedule,
        final_lr_ratio=d.final_lr_ratio,
        scenarios=tuple(cfg.scenarios),
    )


def train_dehazer(cfg: DehazeTrainConfig, run_dir: Path) -> float:
    """Trains; writes ``dehazer.pt`` (the best generator) and returns its validation L1."""
    check_train_dehazer(cfg)
    for name in cfg.scenarios:
        build_scenario(name, cfg.severity)
    L.seed_everything(cfg.seed, workers=True)
    module = DehazeDataModule(cfg.data, list(cfg.scenarios), cfg.severity, cfg.seed, cfg.train_fraction, cfg.gap_frames)
    gan = build_gan(cfg)
    summary = HParamsSummary(dehazer_run_params(cfg), dehazer_run_metrics(cfg))
    checkpoints = fit(gan, module, cfg, run_dir, "val/l1", extra_callbacks=(summary,))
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


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="train_dehazer")
def main(cfg: DehazeTrainConfig) -> float:
    with user_errors("duvio-train-dehazer"):
        return train_dehazer(cfg, Path(HydraConfig.get().runtime.output_dir))


if __name__ == "__main__":
    main()
