"""The table of a water_terms.sh run: per water (every term, one term taken out, the medium alone) and
model, the release's translation RMSE (mean of thirds) per test sequence, and DU-VIO's over U-VIO's.

Usage: python experiments/dehazing_effect/water_terms.py OUT_DIR -> OUT_DIR/water_terms.md
"""

import statistics
import sys
from pathlib import Path

from duvio.evaluation.sweep import read_sweep
from motion_read import model_name

WATERS = ("all_terms", "no_noise", "no_snow", "no_low_light", "no_scatter", "medium_only")

out = Path(sys.argv[1])
lines = ["| water | model | " + " | ".join(["h01", "h07", "h08", "h09"]) + " | DU / U per sequence |", "|---|---|---|---|---|---|---|"]
for water in WATERS:
    if not (out / water).is_dir():
        continue
    errors: dict[str, dict[str, float]] = {}
    for run in read_sweep(out / water)[0]:
        if run.metrics is None:
            continue
        name = model_name(run)
        errors[name] = {seq: statistics.mean(by["turbid"]["model"]["trans_rmse_m"]) for seq, by in run.metrics.items()}
    reference = errors.get("U-VIO", {})
    for name in sorted(errors, key=lambda n: (n != "U-VIO", n)):
        cells = " | ".join(f"{errors[name][s]:.4f}" if s in errors[name] else "-" for s in ("h01", "h07", "h08", "h09"))
        ratios = " / ".join(f"{errors[name][s] / reference[s]:.3f}" for s in ("h01", "h07", "h08", "h09") if s in errors[name] and s in reference)
        lines.append(f"| {water} | {name} | {cells} | {ratios if name != 'U-VIO' else ''} |")
(out / "water_terms.md").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
