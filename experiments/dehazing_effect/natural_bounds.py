"""How much of the turbid veil a blind restoration can remove from natural photographs and from the seabed.

PSNR (dB) on the frames ``duvio-eval-dehazer`` tests (the same crops, degradations and seeds, so the raw
column is its ``identity``), at the 128 x 96 frames of ``experiment=dehazer_odometry``, and on as many
crops of the photographs the dehazers may train on (:data:`duvio.data.natural.NATURAL_TRAIN`, other crops
than training drew):

- ``raw``: the degraded frame;
- ``black point``: a blind global stretch that keeps the frame's mean (the auto-gain restored the clean
  mean) and moves its darkest percentile to black (assumes the clean frame holds a black);
- ``oracle affine``: the best global gain and offset, fitted to the clean frame (not blind: what a
  per-image contrast correction could reach at most);
- each dehazer file given.

Usage: python experiments/dehazing_effect/natural_bounds.py SEVERITY [DEHAZER_FILE ...]
"""

import sys

import torch

from duvio.config import compose_command
from duvio.data.datamodule import DehazeDataModule
from duvio.data.natural import NATURAL_TRAIN, NaturalFrames
from duvio.image_metrics import PIXEL_RANGE, image_metrics
from duvio.models.dehazer import load_dehazer

BLACK_QUANTILE = 0.01


def black_point(frames: torch.Tensor) -> torch.Tensor:
    """Blind: each frame stretched about its mean so that its ``BLACK_QUANTILE`` quantile becomes 0."""
    mean = frames.mean(dim=(1, 2, 3), keepdim=True)
    black = frames.flatten(1).quantile(BLACK_QUANTILE, dim=1).view(-1, 1, 1, 1)
    return mean + (frames - mean) * mean / (mean - black).clamp_min(1e-3)


def oracle_affine(frames: torch.Tensor, clean: torch.Tensor) -> torch.Tensor:
    """Not blind: the least-squares gain and offset per frame that map it closest to the clean frame."""
    mean, clean_mean = frames.mean(dim=(1, 2, 3), keepdim=True), clean.mean(dim=(1, 2, 3), keepdim=True)
    centred = frames - mean
    gain = (centred * (clean - clean_mean)).mean(dim=(1, 2, 3), keepdim=True) / centred.square().mean(dim=(1, 2, 3), keepdim=True)
    return clean_mean + gain * centred


def main(argv: list[str]) -> None:
    """Prints the table for ``SEVERITY [DEHAZER_FILE ...]``."""
    severity, files = float(argv[0]), argv[1:]
    cfg = compose_command("train_dehazer", ["experiment=dehazer_odometry"])
    dehazers = {file: load_dehazer(file)[1].eval() for file in files}
    methods = {"raw": lambda d, c: d, "black point": lambda d, c: black_point(d), "oracle affine": oracle_affine,
               **{file: (lambda d, c, net=net: net(d)) for file, net in dehazers.items()}}
    print(f"| turbid at {severity} | " + " | ".join(methods) + " |")
    print("|---" * (1 + len(methods)) + "|")
    for row in ("natural (held out)", "natural (training photographs)", "seabed (h01, h07)"):
        images = "sequences" if row.startswith("seabed") else "natural"
        data = DehazeDataModule(cfg.data, ["turbid"], severity, 0, test_every=5, progress=False, stages=("test",),
                                water=cfg.water, test_images=images)
        data.prepare_data()
        data.setup("test")
        if row == "natural (training photographs)":
            held_out = data.datasets["test"]
            data.datasets["test"] = NaturalFrames(NATURAL_TRAIN, held_out.size, len(held_out), held_out.seed)
        psnr = {name: image_metrics() for name in methods}
        with torch.no_grad():
            for batch in data.test_dataloader():
                batch = data.prepare_batch(batch, "test")
                for name, method in methods.items():
                    restored = method(batch["degraded"], batch["clean"]).clamp(0, 1)
                    psnr[name].update(restored * PIXEL_RANGE, batch["clean"] * PIXEL_RANGE)
        print(f"| {row} | " + " | ".join(f"{float(psnr[name].compute()['psnr']):.2f}" for name in methods) + " |")


if __name__ == "__main__":
    main(sys.argv[1:])
