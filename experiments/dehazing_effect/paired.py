"""Issue 24's paper-protocol table from one or more ``paper_protocol.sh`` folders: each arm against U-VIO
with the same seed (the A/A arm: with the seed 100 below), per scenario, severity and test sequence.

Usage: python experiments/dehazing_effect/paired.py SWEEP_DIR [SWEEP_DIR ...] [--out FILE] -> prints the
table and writes it to FILE (default: SWEEP_DIR/paired.md when one folder is given). A SWEEP_DIR is a
protocol run (arm sweeps ``uvio/``, ``e2e/``, ...) or its committed copy under ``results/``: per arm
``metrics_ARM.json`` (or ``metrics_ARM_seedS.json``, one per seed) beside the ``overrides_ARM*.yaml`` it ran with.

Arms are paired only within one folder (one protocol run, on one machine): a seed repeated on another
machine is another pair, since the same seed's run differs across machines by more than the A/A spread.
Per row: the mean over pairs of the arm's translation RMSE (mean of thirds) over U-VIO's, in how many
pairs the arm is better, the lowest and highest ratio, and for ``e2e`` the same against ``control``
(a gain beyond extra parameters).
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np

from duvio.evaluation.report import read_metrics
from duvio.evaluation.sweep import read_overrides, read_sweep

ARMS = ("duvio", "both", "e2e", "both_e2e", "control", "aa")
"""Arms against U-VIO; ``both``: the frozen dehazer with the raw frame kept beside it (``dehazer.keep_raw``);
``both_e2e``: the raw frame beside a dehazer fine-tuned through the pose loss (``keep_raw`` and ``trainable``)."""
AA_OFFSET = 100
Cell = tuple[str, str, str]  # (scenario, severity, sequence)


def jobs(folder: Path, arm: str) -> list[tuple[dict[str, str], dict]]:
    """(overrides, metrics) of each finished job of ``arm`` in a protocol run or its committed copy."""
    if (folder / arm).is_dir():
        return [(run.overrides, run.metrics) for run in read_sweep(folder / arm)[0] if run.metrics is not None]
    files = sorted(folder.glob(f"metrics_{arm}.json")) + sorted(folder.glob(f"metrics_{arm}_seed*.json"))
    return [(read_overrides(f.with_name(f.name.replace("metrics_", "overrides_", 1)).with_suffix(".yaml")), read_metrics(f)) for f in files]


def errors(folder: Path, arm: str) -> dict[tuple[str, str, str, int], float]:
    """{(scenario, severity, sequence, seed): the model's translation RMSE, mean of thirds} of one arm."""
    found = {}
    for o, metrics in jobs(folder, arm):
        for sequence, by_scenario in metrics.items():
            for scenario, methods in by_scenario.items():
                found[(scenario, o.get("scenario.severity", "default"), sequence, int(o["seed"]))] = float(np.mean(methods["model"]["trans_rmse_m"]))
    return found


def ratios(sweeps: list[Path]) -> dict[tuple[Cell, str], list[float]]:
    """{(cell, comparison): one ratio per pair}, pairs taken within each folder; the comparisons are
    ``ARM / U-VIO`` (U-VIO of the same seed) and ``e2e / control``."""
    found: dict[tuple[Cell, str], list[float]] = defaultdict(list)
    for sweep in sweeps:
        if not (uvio_errors := errors(sweep, "uvio")):
            raise SystemExit(f"{sweep}: no finished U-VIO job (uvio/ or metrics_uvio*.json) to pair against")
        arms = {"uvio": uvio_errors, **{name: errors(sweep, name) for name in ARMS}}
        for (*cell, seed), uvio in sorted(arms["uvio"].items()):
            cell = tuple(cell)
            for name in ARMS:
                key = (*cell, seed + (AA_OFFSET if name == "aa" else 0))
                if key in arms.get(name, {}):
                    found[(cell, f"{name} / U-VIO")].append(arms[name][key] / uvio)
            if (*cell, seed) in arms.get("e2e", {}) and (*cell, seed) in arms.get("control", {}):
                found[(cell, "e2e / control")].append(arms["e2e"][(*cell, seed)] / arms["control"][(*cell, seed)])
    return found


def table(sweeps: list[Path]) -> str:
    """The markdown table: one row per (cell, comparison)."""
    found = ratios(sweeps)
    lines = ["| scenario | severity | sequence | ratio | mean over pairs | better in | lowest - highest |",
             "|---|---|---|---|---|---|---|"]
    order = {name: i for i, name in enumerate((*(f"{arm} / U-VIO" for arm in ARMS), "e2e / control"))}
    for (cell, name), values in sorted(found.items(), key=lambda item: (item[0][0], order[item[0][1]])):
        lines.append(f"| {' | '.join(cell)} | {name} | {np.mean(values):.3f} | {sum(v < 1 for v in values)} of {len(values)} | "
                     f"{min(values):.3f} - {max(values):.3f} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("sweeps", nargs="+", type=Path, help="paper_protocol.sh folders (arms uvio/, e2e/, ... in each) or their committed copies")
    parser.add_argument("--out", type=Path, help="where to write the table (default: SWEEP_DIR/paired.md for one folder)")
    args = parser.parse_args()
    text = table(args.sweeps)
    print(text)
    out = args.out or (args.sweeps[0] / "paired.md" if len(args.sweeps) == 1 else None)
    if out is not None:
        out.write_text(text + "\n")


if __name__ == "__main__":
    main()
