"""``duvio-eval-dehazer``: PSNR, SSIM, MSE, RMSE and latency of a dehazer and the classical baselines."""

from __future__ import annotations

from pathlib import Path

import hydra
import torch
from hydra.core.hydra_config import HydraConfig

from duvio.cli import user_errors
from duvio.config import DEHAZE_CONF_DIR, DehazeEvalConfig, absolute
from duvio.dehaze_eval import evaluate_dehazer, format_dehazer_metrics
from duvio.models.dehazer import load_dehazer
from duvio.scenarios import build_scenario


def run(cfg: DehazeEvalConfig, out_dir: Path) -> dict:
    for name in cfg.scenarios:
        build_scenario(name, cfg.severity)
    _, generator = load_dehazer(absolute(cfg.ckpt_path))
    cuda = cfg.device == "cuda" or (cfg.device == "auto" and torch.cuda.is_available())
    results = evaluate_dehazer(
        generator, cfg.data, list(cfg.scenarios), out_dir, cfg.severity, cfg.seed, cfg.test_every,
        torch.device("cuda" if cuda else "cpu"),
    )
    print(format_dehazer_metrics(results))
    print(f"wrote {out_dir / 'metrics.json'}")
    return results


@hydra.main(version_base="1.3", config_path=DEHAZE_CONF_DIR, config_name="eval_dehazer")
def main(cfg: DehazeEvalConfig) -> None:
    with user_errors("duvio-eval-dehazer"):
        run(cfg, Path(HydraConfig.get().runtime.output_dir))


if __name__ == "__main__":
    main()
