"""Table III: U-VIO and DU-VIO of a dehazing_effect sweep against our baselines (no motion, the
training split's mean motion, the raw IMU integrated), with the paper's quoted rows beside them.

Usage: python experiments/table3_benchmark/table.py SWEEP_DIR -> SWEEP_DIR/table3.md (also printed)
"""

import statistics
import sys
from pathlib import Path

from duvio.evaluation.sweep import mean_sd, pose_entries

QUOTED = {"OKVIS": (0.0406, 0.1171), "ORB-SLAM3": (0.0198, 0.0212), "VINet": (0.0497, 0.1495), "DU-VIO (paper)": (0.0111, 0.0188)}
"""The paper's Table III on the real AQUALOC h01 / h07 (its metric is not named; quoted, not measured here)."""
METHODS = ("model", "zero_motion", "mean_motion", "imu_only")

sweep = Path(sys.argv[1])
cells: dict = {}
for model, sequence, scenario, methods in pose_entries(sweep):
    for method in METHODS:
        metrics = methods[method]
        cells.setdefault((scenario, model if method == "model" else method, sequence), []).append(
            (statistics.mean(metrics["trans_rmse_m"]), metrics["ate_rmse_m"]))
scenarios = sorted({k[0] for k in cells})
sequences = sorted({k[2] for k in cells})
lines = ["Measured (synthetic test sequences, mean ± sd over seeds; trans = translation RMSE per third, mean, m; ATE m):", "",
         "| scenario | method | " + " | ".join(f"{s} trans | {s} ATE" for s in sequences) + " |", "|---|---|" + "---|---|" * len(sequences)]
for scenario in scenarios:
    for name in ("U-VIO", "DU-VIO", *METHODS[1:]):
        row = []
        for sequence in sequences:
            values = cells.get((scenario, name, sequence), [])
            for k in (0, 1):
                v = [x[k] for x in values]
                row.append("{:.4f} ± {:.4f}".format(*mean_sd(v)) if v else "-")
        lines.append(f"| {scenario} | {name} | " + " | ".join(row) + " |")
lines += ["", "Quoted from the paper (real AQUALOC h01 / h07, metric not named there; not comparable with the rows above):", "",
          "| method | h01 | h07 |", "|---|---|---|", *[f"| {name} | {a} | {b} |" for name, (a, b) in QUOTED.items()]]
(sweep / "table3.md").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
