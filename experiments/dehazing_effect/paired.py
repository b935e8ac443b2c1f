"""Issue 24's paper-protocol table from a ``paper_protocol.sh`` folder: each arm against U-VIO with the
same seed (the A/A arm: with the seed 100 below), per scenario, severity and test sequence.

Usage: python experiments/dehazing_effect/paired.py SWEEP_DIR -> prints the table, writes SWEEP_DIR/paired.md.
Per row: the mean over paired seeds of the arm's translation RMSE (mean of thirds) over U-VIO's, in how
many pairs the arm is better, and for ``e2e`` the same against ``control`` (a gain beyond extra parameters).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from duvio.evaluation.sweep import read_sweep

ARMS = ("duvio", "e2e", "control", "aa")
AA_OFFSET = 100


def errors(arm_dir: Path) -> dict[tuple[str, str, str, int], float]:
    """{(scenario, severity, sequence, seed): the model's translation RMSE, mean of thirds} of one arm."""
    found = {}
    for run in read_sweep(arm_dir)[0]:
        if run.metrics is None:
            continue
        o = run.overrides
        for sequence, by_scenario in run.metrics.items():
            for scenario, methods in by_scenario.items():
                found[(scenario, o.get("scenario.severity", "default"), sequence, int(o["seed"]))] = float(np.mean(methods["model"]["trans_rmse_m"]))
    return found


def table(sweep: Path) -> str:
    arms = {name: errors(sweep / name) for name in ("uvio", *ARMS) if (sweep / name).is_dir()}
    lines = ["| scenario | severity | sequence | arm | arm / U-VIO (mean over pairs) | better in | e2e / control |",
             "|---|---|---|---|---|---|---|"]
    for scenario, severity, sequence in sorted({k[:3] for k in arms["uvio"]}):
        for name in ARMS:
            shift = AA_OFFSET if name == "aa" else 0
            pairs = [(arms[name][(scenario, severity, sequence, seed + shift)], u) for (sc, sv, sq, seed), u in arms["uvio"].items()
                     if (sc, sv, sq) == (scenario, severity, sequence) and (scenario, severity, sequence, seed + shift) in arms.get(name, {})]
            if not pairs:
                continue
            ratios = [a / u for a, u in pairs]
            versus = ""
            if name == "e2e" and "control" in arms:
                both = [(a, arms["control"][k]) for k, a in arms["e2e"].items() if k[:3] == (scenario, severity, sequence) and k in arms["control"]]
                versus = f"{np.mean([a / c for a, c in both]):.3f}" if both else ""
            lines.append(f"| {scenario} | {severity} | {sequence} | {name} | {np.mean(ratios):.3f} | "
                         f"{sum(r < 1 for r in ratios)} of {len(ratios)} | {versus} |")
    return "\n".join(lines)


if __name__ == "__main__":
    folder = Path(sys.argv[1])
    text = table(folder)
    print(text)
    (folder / "paired.md").write_text(text + "\n")
