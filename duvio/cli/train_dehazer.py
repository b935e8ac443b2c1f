"""``duvio-train-dehazer``: train the GAN dehazer; writes ``dehazer.pt`` for DU-VIO."""

from __future__ import annotations

from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig

from duvio.cli import user_errors
from duvio.config import CONF_DIR, DehazeTrainConfig
from duvio.training.runs import train_dehazer


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="train_dehazer")
def main(cfg: DehazeTrainConfig) -> float:
    with user_errors("duvio-train-dehazer"):
        return train_dehazer(cfg, Path(HydraConfig.get().runtime.output_dir))


if __name__ == "__main__":
    main()
