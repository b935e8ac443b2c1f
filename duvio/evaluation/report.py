"""Text tables: one evaluation's metrics, the dehazer's metrics, and evaluations side by side (U-VIO next to DU-VIO)."""

from __future__ import annotations

import math

from pathlib import Path

import numpy as np

from duvio.errors import DataFormatError
from duvio.evaluation.metrics_file import load_metrics


def read_metrics(path: Path, method: str = "model") -> dict:
    """A ``duvio-eval`` ``metrics.json``, checked: every (sequence, scenario) has ``method``'s ATE and RMSEs.

    Raises:
        DataFormatError: naming the file and the missing key.
    """
    kind, run = load_metrics(path)
    if kind != "pose":
        raise DataFormatError(f"{path}: a {kind} metrics.json, not a duvio-eval one")
    for sequence, by_scenario in run.items():
        for scenario, by_method in by_scenario.items():
            for key in ("ate_rmse_m", "trans_rmse_m", "rot_rmse_deg"):
                if key not in by_method.get(method, {}):
                    raise DataFormatError(f"{path}: {sequence}.{scenario}.{method}.{key} is missing")
    return run


def compare(paths: list[Path], names: list[str], method: str = "model") -> str:
    """One row per (sequence, scenario) all runs have: ATE and mean sub-sequence RMSE of ``method`` for each run.

    Raises:
        DataFormatError: a file is not a metrics.json, or the runs share no (sequence, scenario).
    """
    runs = [read_metrics(p, method) for p in paths]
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
    if len(lines) == 2:
        raise DataFormatError(f"{', '.join(map(str, paths))}: no (sequence, scenario) is in every file")
    return "\n".join(lines)


def format_metrics(results: dict) -> str:
    """A text table of ``metrics.json``: one row per (sequence, scenario, method)."""
    header = (
        f"{'sequence':8} {'scenario':10} {'method':14} {'ATE (m)':>8} {'RPE t (m)':>10} {'RPE r (deg)':>11} "
        f"{'GT-RPE t':>9} {'GT-RPE r':>9} {'drift %':>8}  {'sub-seq trans RMSE (m)':>24}  {'sub-seq rot RMSE (deg)':>24}"
    )
    lines = [header, "-" * len(header)]
    for sequence, by_scenario in results.items():
        for scenario, by_method in by_scenario.items():
            for method, m in by_method.items():
                trans = " ".join(f"{v:.4f}" for v in m["trans_rmse_m"])
                rot = " ".join(f"{v:.3f}" for v in m["rot_rmse_deg"])
                lines.append(
                    f"{sequence:8} {scenario:10} {method:14} {m['ate_rmse_m']:8.3f} {m['rpe_trans_m']:10.4f} "
                    f"{m['rpe_rot_deg']:11.3f} {m['gt_rpe_trans_m']:9.4f} {m['gt_rpe_rot_deg']:9.3f} "
                    f"{m['drift_pct']:8.1f}  {trans:>24}  {rot:>24}"
                )
    return "\n".join(lines)


def format_dehazer_metrics(results: dict) -> str:
    """A text table of the dehazer ``metrics.json``."""
    lines = [f"{'scenario':10} {'method':20} {'PSNR (dB)':>9} {'SSIM':>6} {'pair corr':>9} {'MSE':>8} {'RMSE':>6} {'ms/frame':>9}"]
    lines.append("-" * len(lines[0]))
    for scenario, by_method in results.items():
        for name, m in by_method.items():
            lines.append(
                f"{scenario:10} {name:20} {m['psnr']:9.2f} {m['ssim']:6.3f} {m.get('pair_corr', math.nan):9.3f} {m['mse']:8.1f} "
                f"{m['rmse']:6.2f} {m['latency_ms']:9.2f}"
            )
    return "\n".join(lines)
