"""The zero-shot table of a zero_shot.sh sweep: per severity and test sequence, the release's
translation RMSE (mean of thirds) with nothing in front (U-VIO) and with each dehazer (DU-VIO),
their ratio, and the trivial answers beside them.

Usage: python experiments/dehazing_effect/zero_shot.py SWEEP_DIR -> SWEEP_DIR/zero_shot.md
"""

import statistics
import sys
from pathlib import Path

from duvio.evaluation.sweep import read_sweep
from motion_read import model_name

BESIDE = ("zero_motion", "mean_motion", "survey_prior")

sweep = Path(sys.argv[1])
cells: dict = {}
for run in read_sweep(sweep)[0]:
    if run.metrics is None:
        continue
    name = model_name(run)
    severity = float(run.overrides["severity"])
    for sequence, by_scenario in run.metrics.items():
        by_method = by_scenario["turbid"]
        trans = {m: statistics.mean(v["trans_rmse_m"]) for m, v in by_method.items()}
        cells[(severity, sequence, name)] = (trans, by_method["model"]["ate_rmse_m"])
names = sorted({k[2] for k in cells}, key=lambda n: (n != "U-VIO", n))
lines = ["| severity | sequence | model | translation RMSE, mean of thirds (m) | / U-VIO | ATE (m) | "
         + " | ".join(f"{m} (m)" for m in BESIDE) + " |", "|---|---|---|---|---|---|" + "---|" * len(BESIDE)]
for severity, sequence in sorted({k[:2] for k in cells}):
    reference = cells.get((severity, sequence, "U-VIO"))
    for name in names:
        if (severity, sequence, name) not in cells:
            continue
        trans, ate = cells[(severity, sequence, name)]
        ratio = f"{trans['model'] / reference[0]['model']:.3f}" if reference else "-"
        beside = " | ".join(f"{trans[m]:.5f}" if m in trans else "-" for m in BESIDE)
        lines.append(f"| {severity:g} | {sequence} | {name} | {trans['model']:.5f} | {ratio} | {ate:.3f} | {beside} |")
(sweep / "zero_shot.md").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
