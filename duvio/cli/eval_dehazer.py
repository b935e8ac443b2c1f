"""``duvio-eval-dehazer``: PSNR, SSIM, MSE, RMSE and latency of a dehazer and the classical baselines."""

from __future__ import annotations

from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig

from duvio.cli import user_errors
from duvio.config import CONF_DIR, DehazeEvalConfig
from duvio.evaluation.runs import evaluate_dehazer_file


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="eval_dehazer")
def main(cfg: DehazeEvalConfig) -> None:
    with user_errors("duvio-eval-dehazer"):
        evaluate_dehazer_file(cfg, Path(HydraConfig.get().runtime.output_dir))


if __name__ == "__main__":
    main()
