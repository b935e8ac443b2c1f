"""How the release reads the motion in a zero_shot.sh sweep, or each arm of paper_protocol.sh reads it: its
gain and its bias, with and without each dehazer.

For every model of the sweeps (U-VIO, or DU-VIO with one dehazer; a protocol arm's training seed in its
name) and severity, the per-frame
translation read from the forward trajectories (``trajectories/<seq>_turbid_est.tum``) is fitted as
``read = gain * true + bias`` per camera axis over the frame pairs of all its test sequences together
(x ahead, y right, z down; 1 and 0 are right), and each sequence's mean read is printed beside its
mean true motion ahead. A dehazer that helps the network see raises the gain; one that only moves the
bias helps the sequences that move the way the bias points, and harms the others.

Usage: python experiments/dehazing_effect/motion_read.py SWEEP_DIR [SWEEP_DIR ...] -> prints the table, and
writes it to SWEEP_DIR/motion_read.md when one folder is given (a zero_shot.sh sweep, or one arm's sweep of
paper_protocol.sh such as OUT/duvio)
"""

import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from duvio import geometry
from duvio.data.trajectory_files import read_tum
from duvio.evaluation.sweep import Run, read_sweep


def per_frame(path: Path) -> np.ndarray:
    """(N-1, 3) translation between consecutive poses of a TUM file, in the earlier pose's axes."""
    return geometry.consecutive_relative_poses(read_tum(path)[1])[:, :3, 3]


def gain_and_bias(truth: np.ndarray, read: np.ndarray) -> tuple[float, float]:
    """Least-squares ``read = gain * truth + bias`` of (N,) values."""
    (gain, bias), *_ = np.linalg.lstsq(np.column_stack([truth, np.ones_like(truth)]), read, rcond=None)
    return float(gain), float(bias)


def override(run: Run, keys: tuple[str, ...], default: object = None) -> object:
    """The first of ``keys`` that the run's overrides set (a sweep's and a training's names differ)."""
    return next((run.overrides[key] for key in keys if key in run.overrides), default)


def model_name(run: Run) -> str:
    """``U-VIO``, or ``DU-VIO <name>``: the model of one job of a sweep over dehazers (``duvio-eval``'s
    ``dehazer_checkpoint``) or of a protocol arm (``duvio-train``'s ``dehazer.checkpoint``, `` seed S`` added).

    The name is the dehazer file's stem, or its folder's name for a training's own ``dehazer.pt``.
    """
    dehazer = str(override(run, ("dehazer_checkpoint", "dehazer.checkpoint"), "null"))
    file = Path(dehazer)
    name = "U-VIO" if dehazer in ("null", "None") else f"DU-VIO {file.parent.name if file.stem == 'dehazer' else file.stem}"
    return f"{name} seed {run.overrides['seed']}" if "seed" in run.overrides else name


def main(sweeps: list[Path]) -> str:
    pairs = defaultdict(list)  # (severity, model) -> [(sequence, truth, read)]
    for run in (run for sweep in sweeps for run in read_sweep(sweep)[0]):
        if run.metrics is None:
            continue
        name = model_name(run)
        severity = float(override(run, ("severity", "scenario.severity")))
        folder = run.path / "trajectories"
        for sequence in sorted(run.metrics):
            truth, read = per_frame(folder / f"{sequence}_turbid_gt.tum"), per_frame(folder / f"{sequence}_turbid_est.tum")
            pairs[(severity, name)].append((sequence, truth, read))
    sequences = sorted({s for rows in pairs.values() for s, _, _ in rows})
    lines = ["| severity | model | gain x / y / z | bias x / y / z (mm per frame) | "
             + " | ".join(f"{s} ahead, read (true) mm" for s in sequences) + " |", "|---|---|---|---|" + "---|" * len(sequences)]
    for (severity, name), rows in sorted(pairs.items(), key=lambda kv: (kv[0][0], not kv[0][1].startswith("U-VIO"), kv[0][1])):
        truth, read = np.concatenate([t for _, t, _ in rows]), np.concatenate([r for _, _, r in rows])
        fits = [gain_and_bias(truth[:, k], read[:, k]) for k in range(3)]
        means = {s: f"{1e3 * r[:, 0].mean():+.1f} ({1e3 * t[:, 0].mean():+.1f})" for s, t, r in rows}
        lines.append(f"| {severity:g} | {name} | {' / '.join(f'{g:.2f}' for g, _ in fits)} | {' / '.join(f'{1e3 * b:+.1f}' for _, b in fits)} | "
                     + " | ".join(means.get(s, "-") for s in sequences) + " |")
    return "\n".join(lines)


if __name__ == "__main__":
    folders = [Path(arg) for arg in sys.argv[1:]]
    if not folders:
        raise SystemExit(__doc__.split("Usage: ")[1])
    text = main(folders)
    if len(folders) == 1:
        (folders[0] / "motion_read.md").write_text(text + "\n")
    print(text)
