"""``duvio-train``: train the pose network (U-VIO, or DU-VIO with ``dehazer.checkpoint=FILE``)."""

from __future__ import annotations

from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig

from duvio.cli import user_errors
from duvio.config import CONF_DIR, TrainConfig
from duvio.training.runs import train_pose


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="train")
def main(cfg: TrainConfig) -> float:
    with user_errors("duvio-train"):
        return train_pose(cfg, Path(HydraConfig.get().runtime.output_dir))


if __name__ == "__main__":
    main()
