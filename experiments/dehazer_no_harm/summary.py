"""PSNR of each evaluated dehazer next to identity and dark channel prior, per scenario.

Usage: python experiments/dehazer_no_harm/summary.py EVAL_DIR [EVAL_DIR ...] (duvio-eval-dehazer run dirs).
"""

import json
import sys
from pathlib import Path

print("| run | scenario | model PSNR | identity | dark channel prior | model - identity | model - DCP |")
print("|---|---|---|---|---|---|---|")
for folder in sys.argv[1:]:
    metrics = json.loads((Path(folder) / "metrics.json").read_text())
    for scenario, methods in metrics.items():
        model, identity, dcp = (methods[k]["psnr"] for k in ("model", "identity", "dark_channel_prior"))
        gap = "-" if identity == float("inf") else f"{model - identity:+.2f}"
        print(f"| {Path(folder).name} | {scenario} | {model:.2f} | {identity:.2f} | {dcp:.2f} | {gap} | {model - dcp:+.2f} |")
