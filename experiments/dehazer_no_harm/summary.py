"""PSNR of each evaluated dehazer next to identity and dark channel prior, per scenario; then, for runs
named ``<name>_s<seed>_<rest>``, the mean and standard deviation over the seeds.

Usage: python experiments/dehazer_no_harm/summary.py EVAL_DIR [EVAL_DIR ...] (duvio-eval-dehazer run dirs).
"""

import re
import sys
from pathlib import Path

from duvio.evaluation.metrics_file import load_metrics
from duvio.evaluation.sweep import mean_sd

runs = {Path(folder).name: load_metrics(Path(folder) / "metrics.json")[1] for folder in sys.argv[1:]}
print("| run | scenario | model PSNR | identity | dark channel prior | model - identity | model - DCP |")
print("|---|---|---|---|---|---|---|")
groups: dict = {}
for name, metrics in runs.items():
    for scenario, methods in metrics.items():
        model, identity, dcp = (methods[k]["psnr"] for k in ("model", "identity", "dark_channel_prior"))
        gap = "-" if identity == float("inf") else f"{model - identity:+.3f}"
        print(f"| {name} | {scenario} | {model:.2f} | {identity:.2f} | {dcp:.2f} | {gap} | {model - dcp:+.2f} |")
        group = re.sub(r"_s\d+(_|$)", r"\1", name)
        if group != name:
            groups.setdefault((group, scenario), []).append((model, None if gap == "-" else model - identity, model - dcp))
if groups:
    print("\n| runs | scenario | seeds | model PSNR | model - identity (min) | model - DCP (min) |")
    print("|---|---|---|---|---|---|")
    for (group, scenario), values in groups.items():
        def spread(column: int, sign: str = "+", digits: int = 3, smallest: bool = True) -> str:
            v = [row[column] for row in values]
            mean, sd = mean_sd(v)
            text = f"{mean:{sign}.{digits}f} ± {sd:.{digits}f}"
            return text + (f" ({min(v):+.{digits}f})" if smallest else "")
        gain = "-" if values[0][1] is None else spread(1)
        print(f"| {group} | {scenario} | {len(values)} | {spread(0, '', 2, False)} | {gain} | {spread(2)} |")
