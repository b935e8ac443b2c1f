"""Final validation loss of the quickstart runs that quality.sh made, per precision and seed."""

import csv
import statistics
import sys
from pathlib import Path


def final_val_loss(run: Path) -> float:
    with open(run / "csv" / "metrics.csv", newline="") as f:
        values = [float(row["val/loss"]) for row in csv.DictReader(f) if row.get("val/loss")]
    return values[-1]


def main(root: str) -> None:
    losses = {}
    for precision in ("bf16-mixed", "32-true"):
        for seed in (0, 1, 2):
            losses[precision, seed] = final_val_loss(Path(root) / f"{precision}-seed{seed}")
    print("| seed | bf16-mixed val/loss | 32-true val/loss | bf16 / fp32 |\n|---|---|---|---|")
    for seed in (0, 1, 2):
        bf16, fp32 = losses["bf16-mixed", seed], losses["32-true", seed]
        print(f"| {seed} | {bf16:.4e} | {fp32:.4e} | {bf16 / fp32:.3f} |")
    means = {p: statistics.mean(losses[p, s] for s in (0, 1, 2)) for p in ("bf16-mixed", "32-true")}
    print(f"| mean | {means['bf16-mixed']:.4e} | {means['32-true']:.4e} | {means['bf16-mixed'] / means['32-true']:.3f} |")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "outputs/precision")
