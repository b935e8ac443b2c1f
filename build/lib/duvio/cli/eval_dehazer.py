"""``duvio-eval-dehazer``: PSNR, SSIM, MSE, RMSE and latency of a dehazer and the classical baselines."""

from __future__ import annotations

from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import OmegaConf

from duvio.cli import recorded_frames, resolve_device, user_errors
from duvio.config import CONF_DIR, DehazeEvalConfig, absolute
from duvio.evaluation.images import evaluate_dehazer
from duvio.evaluation.report import format_dehazer_metrics
from duvio.models.dehazer import load_dehazer
from duvio.scenarios import build_scenario


def run(cfg: DehazeEvalConfig, out_dir: Path) -> dict:
    for name in cfg.scenarios:
        build_scenario(name, cfg.severity)
    spec, generator = load_dehazer(absolute(cfg.ckpt_path))
    data = OmegaConf.merge(cfg.data, recorded_frames(spec.get("frames"), cfg.image_size, cfg.ckpt_path))
    results = evaluate_dehazer(
        generator, data, list(cfg.scenarios), out_dir, cfg.severity, cfg.seed, cfg.test_every,
        resolve_device(cfg.device),
    )
    print(format_dehazer_metrics(results))
    print(f"wrote {out_dir / 'metrics.json'}")
    return results


@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="eval_dehazer")
def main(cfg: DehazeEvalConfig) -> None:
    with user_errors("duvio-eval-dehazer"):
        run(cfg, Path(HydraConfig.get().runtime.output_dir))


if __name__ == "__main__":
    main()
