"""What the pose network sees of the motion: raw and dehazed frame pairs against the clean ones.

For every test window of a pose checkpoint's data, under a scenario, compares each consecutive pair
of frames, raw and through a dehazer, with the same pair of clean frames: the PSNR of the frames,
and how far the change between the two frames (what carries the motion) departs from the clean
change after the best gain (a loss of contrast scales the change; noise, snow and flicker the gain
cannot explain add to it): ``|| dx - a dc || / || dc ||`` with ``a`` fitted per pair.

Usage: python experiments/dehazing_effect/frame_pairs.py DATA_ROOT POSE_CKPT DEHAZER_FILE [SCENARIO ...]
-> a Markdown table (mean over the pairs of h01 and h07; default scenarios distortion, turbid).
"""

import sys

import torch
from omegaconf import OmegaConf
from torch.utils.data import default_collate

from duvio.config import DataConfig, ScenarioConfig
from duvio.data.datamodule import PoseDataModule
from duvio.data.transforms import recorded_frames
from duvio.models.dehazer import load_dehazer
from duvio.tasks.pose import PoseTask


def pair_scores(frames: torch.Tensor, clean: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """(T, 1, H, W) frames and their clean counterparts -> PSNR per frame (T,), unexplained change per pair (T-1,)."""
    mse = (frames - clean).square().flatten(1).mean(1)
    psnr = -10 * torch.log10(mse)  # frames in [0, 1]; inf for identical frames
    change, clean_change = (frames[1:] - frames[:-1]).flatten(1), (clean[1:] - clean[:-1]).flatten(1)
    gain = (change * clean_change).sum(1) / clean_change.square().sum(1)
    residual = (change - gain[:, None] * clean_change).norm(dim=1) / clean_change.norm(dim=1)
    return psnr, residual


@torch.no_grad()
def main(root: str, checkpoint: str, dehazer_file: str, scenarios: list[str]) -> None:
    task = PoseTask.load_from_checkpoint(checkpoint, map_location="cpu", weights_only=True)
    data = OmegaConf.merge(OmegaConf.structured(DataConfig(root=root)), recorded_frames(task.frames, None, checkpoint))
    _, dehazer = load_dehazer(dehazer_file)
    print("| scenario | frames | PSNR (dB) | change the gain cannot explain (x clean change) |")
    print("|---|---|---|---|")
    original = PoseDataModule.test_split(data, ScenarioConfig(test="original"), progress=False)
    dataset = original.datasets["test"]
    for scenario in scenarios:
        degrading = PoseDataModule.test_split(data, ScenarioConfig(test=scenario), progress=False)
        scores: dict = {"raw": ([], []), "dehazed": ([], [])}
        for item in range(len(dataset)):
            batch = default_collate([dataset[item]])
            clean = original.prepare_batch(dict(batch), "test")["frames"][0]
            raw = degrading.prepare_batch(dict(batch), "test")["frames"][0]
            for name, frames in (("raw", raw), ("dehazed", dehazer(raw))):
                psnr, residual = pair_scores(frames, clean)
                scores[name][0].append(psnr)
                scores[name][1].append(residual)
        for name, (psnr, residual) in scores.items():
            print(f"| {scenario} | {name} | {torch.cat(psnr).mean():.2f} | {torch.cat(residual).mean():.3f} |")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4:] or ["distortion", "turbid"])
