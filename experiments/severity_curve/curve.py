"""Table and plot of a severity_curve run: per model and test sequence, ATE and mean translation RMSE
against turbidity severity. Usage: python experiments/severity_curve/curve.py OUT_DIR -> OUT_DIR/severity.{md,png}"""

import json
import statistics
import sys
from pathlib import Path

from matplotlib.figure import Figure

out = Path(sys.argv[1])
points: dict = {}
for folder in sorted(out.glob("*_severity_*")):
    name, severity = folder.name.rsplit("_severity_", 1)
    for sequence, by_scenario in json.loads((folder / "metrics.json").read_text()).items():
        model = by_scenario["turbid"]["model"]
        points.setdefault((name, sequence), []).append((float(severity), model["ate_rmse_m"], statistics.mean(model["trans_rmse_m"])))
lines = ["| model | sequence | severity | ATE (m) | translation RMSE per third, mean (m) |", "|---|---|---|---|---|"]
figure = Figure(figsize=(9, 3.5))
ate_axes, trans_axes = figure.subplots(1, 2)
for (name, sequence), values in sorted(points.items()):
    values.sort()
    lines += [f"| {name} | {sequence} | {s:g} | {ate:.4f} | {trans:.5f} |" for s, ate, trans in values]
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
