"""The table of a turbid_terms.sh run: per step and test sequence, the release's translation RMSE
(mean of thirds) and ATE, against the clean frames' (the zero-shot sweep's severity 0, or ``--clean``).

Usage: python experiments/dehazing_effect/turbid_terms.py SWEEP_DIR [CLEAN_METRICS_JSON] -> SWEEP_DIR/turbid_terms.md
"""

import statistics
import sys
from pathlib import Path

from duvio.evaluation.metrics_file import load_metrics

sweep = Path(sys.argv[1])
clean = {}
if len(sys.argv) > 2:
    for sequence, by_scenario in load_metrics(Path(sys.argv[2]))[1].items():
        (by_method,) = by_scenario.values()
        clean[sequence] = statistics.mean(by_method["model"]["trans_rmse_m"])
lines = ["| step | sequence | translation RMSE, mean of thirds (m) | / clean | ATE (m) |", "|---|---|---|---|---|"]
for step in sorted(p for p in sweep.iterdir() if (p / "metrics.json").is_file()):
    for sequence, by_scenario in load_metrics(step / "metrics.json")[1].items():
        model = by_scenario["turbid"]["model"]
        trans = statistics.mean(model["trans_rmse_m"])
        ratio = f"{trans / clean[sequence]:.2f}" if sequence in clean else "-"
        lines.append(f"| {step.name} | {sequence} | {trans:.5f} | {ratio} | {model['ate_rmse_m']:.3f} |")
(sweep / "turbid_terms.md").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
