"""Translation error against turbidity severity: a table and a PNG from duvio-eval runs.

Usage: python experiments/motion_from_images/plot_severity.py OUT.png RUN_0.00 RUN_0.25 ...
where each RUN_s is a duvio-eval output folder (metrics.json) evaluated with ``severity=s``.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure


def severity_of(run: Path) -> float:
    """The severity a duvio-eval run was made with (its Hydra overrides, or the folder name's suffix)."""
    overrides = run / ".hydra" / "overrides.yaml"
    if overrides.is_file():
        for line in overrides.read_text().splitlines():
            if "severity=" in line:
                return float(line.split("severity=")[1])
    return float(run.name.rsplit("_", 1)[-1])


def main(out: str, runs: list[str]) -> None:
    rows = []
    for run in map(Path, runs):
        metrics = json.loads((run / "metrics.json").read_text())
        for sequence, by_scenario in metrics.items():
            for scenario, by_method in by_scenario.items():
                rows.append((severity_of(run), sequence, scenario, by_method))
    rows.sort(key=lambda r: (r[1], r[2], r[0]))
    methods = ("model", "vision_only", "mean_motion", "zero_motion")
    print(f"{'sequence':8} {'scenario':10} {'severity':>8} " + " ".join(f"{m + ' trans (m)':>24}" for m in methods))
    figure = Figure(figsize=(7, 4))
    axes = figure.add_subplot()
    for sequence in sorted({r[1] for r in rows}):
        for scenario in sorted({r[2] for r in rows if r[1] == sequence}):
            chosen = [r for r in rows if r[1] == sequence and r[2] == scenario]
            for severity, _, _, by_method in chosen:
                cells = " ".join(f"{np.mean(by_method[m]['trans_rmse_m']):24.4f}" for m in methods)
                print(f"{sequence:8} {scenario:10} {severity:8.2f} {cells}")
            severities = [r[0] for r in chosen]
            for method, style in (("model", "-o"), ("mean_motion", ":")):
                values = [np.mean(r[3][method]["trans_rmse_m"]) for r in chosen]
                axes.plot(severities, values, style, label=f"{sequence} {scenario} {method}")
    axes.set_xlabel("turbidity severity")
    axes.set_ylabel("translation RMSE per frame (m, mean of thirds)")
    axes.legend(fontsize=7)
    figure.tight_layout()
    figure.savefig(out, dpi=100)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2:])
