"""The pose terms (duvio.tasks.dehaze.PoseFeatureLoss and PoseReadLoss) of the raw turbid frames and of
each dehazer, over the first 96 validation pairs (h03, h05) at one severity, with the release.

Usage: python experiments/dehazing_effect/pose_features.py SEVERITY [DEHAZER_FILE ...]
"""

import sys
from itertools import islice

import torch

from duvio.config import compose_command
from duvio.data.datamodule import DehazeDataModule
from duvio.models.dehazer import load_dehazer
from duvio.tasks.dehaze import PoseFeatureLoss, PoseReadLoss
from duvio.tasks.pose import PoseTask

RELEASE = "experiments/motion_from_images/uvio_motion.ckpt"
BATCHES = 6

severity, files = float(sys.argv[1]), sys.argv[2:]
cfg = compose_command("train_dehazer", ["experiment=dehazer_odometry", f"severity={severity}", "scenarios=[turbid]"])
net = PoseTask.from_checkpoint(RELEASE)[0].net
terms = {"pose-feature": PoseFeatureLoss(net.visual), "pose-read": PoseReadLoss(net)}
data = DehazeDataModule(cfg.data, ["turbid"], severity, cfg.seed, cfg.train_fraction, cfg.gap_frames, water=cfg.water,
                        next_frame=True, progress=False)
data.setup("validate")
fronts = {"raw frames": lambda frames: frames, **{file: load_dehazer(file)[1].eval() for file in files}}
totals = {(name, kind): 0.0 for name in fronts for kind in terms}
with torch.no_grad():
    for batch in islice(data.val_dataloader(), BATCHES):
        batch = data.prepare_batch(batch, "val")
        for name, front in fronts.items():
            seen = front(batch["degraded"]), front(batch["degraded_next"])
            for kind, term in terms.items():
                totals[name, kind] += float(term(*seen, batch["clean"], batch["clean_next"]))
for name in fronts:
    print(f"severity {severity:g}, {name}: " + ", ".join(f"{kind} term {totals[name, kind] / BATCHES:.3f}" for kind in terms))
