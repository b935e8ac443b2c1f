"""Study: ``duvio-train-dehazer`` with half of its natural crops replaced by procedural dead-leaves images.

A dead-leaves image (occluding discs of power-law radii and uniform grey levels, here under a smooth
shading and a random gamma) has the scale and occlusion statistics of natural photographs without being
any one of them: the test of whether a dehazer trained on more varied scenes than scikit-image's nine
photographs carries over to the four held out. Measured once (README, "Natural photographs"): it does not.

Usage: python experiments/dehazing_effect/dead_leaves.py OVERRIDE ...   (duvio-train-dehazer's overrides)
"""

import sys

import cv2
import numpy as np
import torch

import duvio.data.datamodule
from duvio.data.natural import NaturalFrames, crop_pair


def dead_leaves(rng: np.random.Generator, height: int = 512, width: int = 640, discs: int = 8000) -> np.ndarray:
    """(H, W) uint8: ``discs`` discs of radii 3-160 px with density ~ r^-3, each over the ones before it."""
    r_min, r_max = 3.0, 160.0
    canvas = np.full((height, width), rng.uniform(0, 255), np.float32)
    radius = (r_min**-2 - rng.random(discs) * (r_min**-2 - r_max**-2)) ** -0.5
    x, y = rng.uniform(-r_max, width + r_max, discs), rng.uniform(-r_max, height + r_max, discs)
    for k, grey in enumerate(rng.uniform(0, 255, discs)):
        cv2.circle(canvas, (int(x[k]), int(y[k])), int(radius[k]), float(grey), -1, lineType=cv2.LINE_AA)
    canvas = cv2.GaussianBlur(canvas, (0, 0), rng.uniform(0.5, 1.5))
    shade = cv2.resize(rng.uniform(0.5, 1.0, (4, 5)).astype(np.float32), (width, height), interpolation=cv2.INTER_CUBIC)
    return (255.0 * (np.clip(canvas * shade, 0, 255) / 255.0) ** rng.uniform(0.7, 1.5)).astype(np.uint8)


class WithDeadLeaves(NaturalFrames):
    """Even items: a fresh dead-leaves pair; odd items: the photographs' crops, as before."""

    def __getitem__(self, item: int) -> dict:
        if item % 2:
            return super().__getitem__(item // 2)
        rng = np.random.default_rng([self.seed, item, 7])
        first, second = crop_pair(dead_leaves(rng), self.size, rng, self.max_shift)
        sample = {"frame": torch.from_numpy(first)[None], "index": self.first_index + item, "sequence": 0, "row": item}
        if self.next_frame:
            sample["next_frame"] = torch.from_numpy(second)[None]
        return sample


if __name__ == "__main__":
    duvio.data.datamodule.NaturalFrames = WithDeadLeaves  # duvio-train-dehazer builds natural crops for training only
    from duvio.cli.train_dehazer import main

    sys.argv = ["duvio-train-dehazer", *sys.argv[1:]]
    main()
