"""The paper's Figures 6-9 from a dehazing_effect sweep: translation and rotation RMSE per third of
h01 and h07, U-VIO against DU-VIO per scenario (mean over seeds, error bars one standard deviation).

Usage: python experiments/dehazing_effect/per_third.py SWEEP_DIR  -> SWEEP_DIR/per_third_{trans,rot}.png and per_third.md
"""

import statistics
import sys
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from duvio.evaluation.sweep import mean_sd, pose_entries

sweep = Path(sys.argv[1])
cells: dict = {}
for model, sequence, scenario, methods in pose_entries(sweep):
    for key in ("trans_rmse_m", "rot_rmse_deg"):
        for third, value in enumerate(methods["model"][key]):
            cells.setdefault((key, scenario, sequence, third, model), []).append(value)
lines = ["| metric | scenario | sequence | third | U-VIO mean ± sd | DU-VIO mean ± sd | DU-VIO / U-VIO | seeds |", "|---|---|---|---|---|---|---|---|"]
for key, unit in (("trans_rmse_m", "m"), ("rot_rmse_deg", "deg")):
    cases = sorted({(scenario, sequence, third) for (k, scenario, sequence, third, _) in cells if k == key})
    figure = Figure(figsize=(max(6.0, 0.8 * len(cases)), 4.0))
    axes = figure.subplots()
    for offset, model in ((-0.2, "U-VIO"), (0.2, "DU-VIO")):
        stats = [cells.get((key, *case, model), [np.nan]) for case in cases]
        axes.bar(np.arange(len(cases)) + offset, [np.mean(s) for s in stats], 0.4,
                 yerr=[mean_sd(s)[1] for s in stats], capsize=3, label=model)
    axes.set_xticks(np.arange(len(cases)), [f"{seq} {scen}\npart {t + 1}" for scen, seq, t in cases], fontsize=7)
    axes.set_ylabel(f"{key.split('_')[0]} RMSE ({unit})")
    axes.legend()
    figure.tight_layout()
    figure.savefig(sweep / f"per_third_{key.split('_')[0]}.png", dpi=120)
    for case in cases:
        u, d = (cells.get((key, *case, m), []) for m in ("U-VIO", "DU-VIO"))
        fmt = lambda v: "{:.4g} ± {:.2g}".format(*mean_sd(v)) if v else "-"
        ratio = f"{statistics.mean(d) / statistics.mean(u):.3f}" if u and d else "-"
        lines.append(f"| {key} | {case[0]} | {case[1]} | {case[2] + 1} | {fmt(u)} | {fmt(d)} | {ratio} | {len(u)} / {len(d)} |")
(sweep / "per_third.md").write_text("\n".join(lines) + "\n")
print("\n".join(lines))
