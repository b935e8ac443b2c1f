"""``duvio-train``: train the pose network (U-VIO, or DU-VIO with ``dehazer.checkpoint=FILE``)."""

from __future__ import annotations

import hydra

from duvio.cli import hydra_command, hydra_run_dir
from duvio.config import CONF_DIR, TrainConfig
from duvio.training.runs import train_pose


@hydra_command("duvio-train")
@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="train")
def main(cfg: TrainConfig) -> float:
    with hydra_run_dir("duvio-train") as run_dir:
        return train_pose(cfg, run_dir)


if __name__ == "__main__":
    main()
