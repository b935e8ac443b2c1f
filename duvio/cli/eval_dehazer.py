"""``duvio-eval-dehazer``: PSNR, SSIM, MSE, RMSE and latency of a dehazer and the classical baselines."""

from __future__ import annotations

import hydra

from duvio.cli import hydra_command, hydra_run_dir
from duvio.config import CONF_DIR, DehazeEvalConfig
from duvio.evaluation.runs import evaluate_dehazer_file


@hydra_command("duvio-eval-dehazer")
@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="eval_dehazer")
def main(cfg: DehazeEvalConfig) -> None:
    with hydra_run_dir("duvio-eval-dehazer") as run_dir:
        evaluate_dehazer_file(cfg, run_dir)


if __name__ == "__main__":
    main()
