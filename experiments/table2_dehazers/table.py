"""Table II: a dehazer against identity, CLAHE and dark channel prior per scenario (a
``duvio-eval-dehazer`` metrics.json), with the paper's quoted rows beside them.

Usage: python experiments/table2_dehazers/table.py EVAL_DIR [EVAL_DIR ...] -> printed Markdown
(several EVAL_DIRs: e.g. the training size, twice it, the held-out seabed look; each a section).
"""

import sys
from pathlib import Path

from duvio.evaluation.metrics_file import load_metrics

QUOTED = {"FDA": 24.07, "DehazeFormer-B": 25.53, "FFA-Net": 24.94}
"""PSNR (dB) of the paper's Table II on its own data (quoted, not measured here)."""

lines = []
for folder in map(Path, sys.argv[1:]):
    metrics = load_metrics(folder / "metrics.json")[1]
    methods = list(next(iter(metrics.values())))
    lines += [f"`{folder.name}` (PSNR dB / SSIM on the 0-255 scale):", "",
              "| method | " + " | ".join(metrics) + " |", "|---|" + "---|" * len(metrics)]
    for method in methods:
        cells = [f"{metrics[s][method]['psnr']:.2f} / {metrics[s][method]['ssim']:.3f}" for s in metrics]
        lines.append(f"| {'ours' if method == 'model' else method} | " + " | ".join(cells) + " |")
    lines.append("")
lines += ["Quoted from the paper (its own data; not comparable with the rows above):", "", "| method | PSNR (dB) |", "|---|---|",
          *[f"| {name} | {psnr} |" for name, psnr in QUOTED.items()]]
print("\n".join(lines))
