"""The trivial answer that a per-frame error rewards in murky water: U-VIO's own read, shrunk.

For each U-VIO job of a zero_shot.sh sweep, the release's forward translation per frame is multiplied
by each factor s (the rotations kept) and chained again; the table gives the translation RMSE (mean of
thirds) and the ATE of each, beside each DU-VIO job of the same severity. Where the network's read is
mostly noise, shrinking it towards no motion lowers the per-frame error and raises the ATE: a
dehazer whose gain a shrunk read of the raw frames also reaches, at the same ATE, has not made the
network see the motion better.

Usage: python experiments/dehazing_effect/shrunk_read.py SWEEP_DIR [--shrink 1 0.8 0.6 0.4 0]
    -> SWEEP_DIR/shrunk_read.md
"""

import argparse
from pathlib import Path

import numpy as np

from duvio import geometry
from duvio.data.trajectory_files import read_tum
from duvio.evaluation.metrics import ate_rmse, subsequence_rmse
from duvio.evaluation.sweep import read_sweep
from motion_read import model_name


def shrunk(poses: np.ndarray, factor: float) -> np.ndarray:
    """(N, 4, 4) poses whose translation from each frame to the next is ``factor`` times the original."""
    steps = geometry.consecutive_relative_poses(poses)
    steps[:, :3, 3] *= factor
    return geometry.chain(poses[0], steps)


def scores(estimate: np.ndarray, reference: np.ndarray) -> tuple[float, float]:
    """(translation RMSE, mean of thirds; ATE) of (N, 4, 4) poses against the reference, as duvio-eval gives them."""
    vectors = [np.stack([geometry.pose_to_vector(p) for p in geometry.consecutive_relative_poses(x)]) for x in (estimate, reference)]
    return float(np.mean(subsequence_rmse(*vectors)[0])), ate_rmse(estimate, reference)


def main(sweep: Path, factors: list[float]) -> str:
    rows = {}  # (severity, sequence) -> [(model, rmse, ate)]
    for run in read_sweep(sweep)[0]:
        if run.metrics is None:
            continue
        name, severity = model_name(run), float(run.overrides["severity"])
        folder = run.path / "trajectories"
        for sequence in sorted(run.metrics):
            reference, estimate = (read_tum(folder / f"{sequence}_turbid_{kind}.tum")[1] for kind in ("gt", "est"))
            entries = rows.setdefault((severity, sequence), [])
            if name == "U-VIO":
                entries += [(f"U-VIO x {s:g}", *scores(shrunk(estimate, s), reference)) for s in factors]
            else:
                entries.append((name, *scores(estimate, reference)))
    lines = ["| severity | sequence | model | translation RMSE, mean of thirds (m) | / U-VIO | ATE (m) |", "|---|---|---|---|---|---|"]
    for (severity, sequence), entries in sorted(rows.items()):
        raw = next((rmse for model, rmse, _ in entries if model == "U-VIO x 1"), float("nan"))
        entries.sort(key=lambda entry: not entry[0].startswith("U-VIO"))  # stable: the factors in their order, then the dehazers
        lines += [f"| {severity:g} | {sequence} | {model} | {rmse:.5f} | {rmse / raw:.3f} | {ate:.3f} |" for model, rmse, ate in entries]
    return "\n".join(lines)


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("sweep", type=Path)
    parser.add_argument("--shrink", type=float, nargs="+", default=[1.0, 0.8, 0.6, 0.4, 0.0], help="factors on U-VIO's read (1 first: the ratio's base)")
    args = parser.parse_args()
    text = main(args.sweep, args.shrink)
    (args.sweep / "shrunk_read.md").write_text(text + "\n")
    print(text)
