"""Validation loss per epoch of duvio-train runs, from their TensorBoard logs, as a Markdown table.

Usage: python experiments/quickstart_vs_baselines/val_curve.py RUN_DIR [RUN_DIR ...] (each a
``duvio-train`` run dir; its ``tensorboard/`` is read).
"""

from __future__ import annotations

import sys
from pathlib import Path

from tensorboard.backend.event_processing.event_accumulator import EventAccumulator


def val_losses(run: Path) -> list[float]:
    """The ``val/loss`` logged at the end of each epoch of one run."""
    events = EventAccumulator(str(run / "tensorboard"), size_guidance={"scalars": 0})
    events.Reload()
    return [event.value for event in events.Scalars("val/loss")]


def main(runs: list[str]) -> None:
    curves = {run: val_losses(Path(run)) for run in runs}
    epochs = max(len(curve) for curve in curves.values())
    print("| run | " + " | ".join(str(e + 1) for e in range(epochs)) + " |")
    print("|---|" + "---|" * epochs)
    for run, curve in curves.items():
        cells = [f"{value * 1e4:.2f}" for value in curve] + [""] * (epochs - len(curve))
        print(f"| {run} | " + " | ".join(cells) + " |")
    print("\n(val/loss x 1e4, per epoch)")


if __name__ == "__main__":
    main(sys.argv[1:])
