"""``duvio-train-dehazer``: train the GAN dehazer; writes ``dehazer.pt`` for DU-VIO."""

from __future__ import annotations

import hydra

from duvio.cli import hydra_command, hydra_run_dir
from duvio.config import CONF_DIR, DehazeTrainConfig
from duvio.training.runs import train_dehazer


@hydra_command("duvio-train-dehazer")
@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="train_dehazer")
def main(cfg: DehazeTrainConfig) -> float:
    with hydra_run_dir("duvio-train-dehazer") as run_dir:
        return train_dehazer(cfg, run_dir)


if __name__ == "__main__":
    main()
