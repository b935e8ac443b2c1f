"""Side-by-side tables of evaluations (e.g. U-VIO next to DU-VIO), from their ``metrics.json``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np


def compare(paths: list[Path], names: list[str], method: str = "model") -> str:
    """One row per (sequence, scenario): ATE and mean sub-sequence RMSE of ``method`` for each run."""
    runs = [json.loads(Path(p).read_text()) for p in paths]
    columns = [f"{name} {what}" for name in names for what in ("ATE (m)", "trans (m)", "rot (deg)")]
    header = f"{'sequence':8} {'scenario':10} " + " ".join(f"{c:>18}" for c in columns)
    lines = [header, "-" * len(header)]
    for sequence, by_scenario in runs[0].items():
        for scenario in (s for s in by_scenario if all(s in run.get(sequence, {}) for run in runs)):
            cells = []
            for run in runs:
                m = run[sequence][scenario][method]
                cells += [m["ate_rmse_m"], float(np.mean(m["trans_rmse_m"])), float(np.mean(m["rot_rmse_deg"]))]
            lines.append(f"{sequence:8} {scenario:10} " + " ".join(f"{v:18.4f}" for v in cells))
    return "\n".join(lines)
