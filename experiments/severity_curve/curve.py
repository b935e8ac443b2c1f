"""Table and plot of a severity_curve run: per model and test sequence, ATE and mean translation RMSE
against turbidity severity, with the vision-only ablation and the trivial answers beside them.
Usage: python experiments/severity_curve/curve.py OUT_DIR -> OUT_DIR/severity.{md,png}"""

import statistics
import sys
from pathlib import Path

from matplotlib.figure import Figure

from duvio.evaluation.metrics_file import load_metrics

BESIDE = ("vision_only", "mean_motion", "zero_motion")
"""Translation RMSE columns printed beside the model's."""

out = Path(sys.argv[1])
points: dict = {}
for folder in sorted(out.glob("*_severity_*")):
    name, severity = folder.name.rsplit("_severity_", 1)
    for sequence, by_scenario in load_metrics(folder / "metrics.json")[1].items():
        by_method = by_scenario["turbid"]
        beside = [statistics.mean(by_method[m]["trans_rmse_m"]) for m in BESIDE]
        model = by_method["model"]
        points.setdefault((name, sequence), []).append((float(severity), model["ate_rmse_m"], statistics.mean(model["trans_rmse_m"]), *beside))
lines = ["| model | sequence | severity | ATE (m) | translation RMSE per third, mean (m) | " + " | ".join(f"{m} (m)" for m in BESIDE) + " |",
         "|---|---|---|---|---|" + "---|" * len(BESIDE)]
figure = Figure(figsize=(9, 3.5))
ate_axes, trans_axes = figure.subplots(1, 2)
for (name, sequence), values in sorted(points.items()):
    values.sort()
    lines += [f"| {name} | {sequence} | {s:g} | {ate:.4f} | {trans:.5f} | " + " | ".join(f"{v:.5f}" for v in rest) + " |"
              for s, ate, trans, *rest in values]
    severities = [v[0] for v in values]
    ate_axes.plot(severities, [v[1] for v in values], marker="o", label=f"{name} {sequence}")
    trans_axes.plot(severities, [v[2] for v in values], marker="o", label=f"{name} {sequence}")
for axes, label in ((ate_axes, "ATE (m)"), (trans_axes, "translation RMSE per third, mean (m)")):
    axes.set_xlabel("turbidity severity")
    axes.set_ylabel(label)
trans_axes.legend(fontsize=7)
figure.tight_layout()
figure.savefig(out / "severity.png", dpi=120)
(out / "severity.md").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
