"""The scale a model reads on recorded sequences, by the camera's altitude: from ``duvio-eval``'s trajectories.

For each sequence, frame pairs are put in altitude bins (the ground truth's camera height above the
seabed, z = 0 in duvio's synthetic worlds) and each bin's least-squares scale of the estimated
per-frame translation on the true one is printed (1 = right; the pair count in brackets). Pairs
slower than ``--slowest`` m per frame are left out (their ratio is noise).

    python experiments/robust_motion/scale_by_altitude.py RUN_DIR h92 h90 ... [--method vision_only] [--scenario original]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from duvio import geometry
from duvio.data.trajectory_files import read_tum


def translations(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(N-1, 3) per-frame translations in the first frame's axes and (N-1,) mean heights of each pair."""
    _, poses = read_tum(path)
    return geometry.consecutive_relative_poses(poses)[:, :3, 3], 0.5 * (poses[:-1, 2, 3] + poses[1:, 2, 3])


def scale_by_altitude(truth: np.ndarray, estimate: np.ndarray, altitude: np.ndarray, edges: list[float], slowest: float,
                      fewest: int = 20) -> list[tuple[float, int] | None]:
    """Per altitude bin ``[edges[i], edges[i+1])``: (least-squares scale, pairs), or None below ``fewest`` pairs."""
    moving = np.linalg.norm(truth, axis=1) > slowest
    cells = []
    for low, high in zip(edges[:-1], edges[1:]):
        chosen = moving & (altitude >= low) & (altitude < high)
        t, e = truth[chosen], estimate[chosen]
        cells.append((float((e * t).sum() / (t * t).sum()), int(chosen.sum())) if chosen.sum() >= fewest else None)
    return cells


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path, help="a duvio-eval run dir (its trajectories/ folder)")
    parser.add_argument("sequences", nargs="+")
    parser.add_argument("--method", default="est", help="est (the model), vision_only, inertial_only, ...")
    parser.add_argument("--scenario", default="original")
    parser.add_argument("--edges", type=float, nargs="+", default=[1.2, 1.6, 2.0, 2.4, 2.8], help="altitude bins (m)")
    parser.add_argument("--slowest", type=float, default=0.004, help="m per frame")
    args = parser.parse_args()
    bins = [f"{low}-{high} m" for low, high in zip(args.edges[:-1], args.edges[1:])]
    print(f"| sequence | {' | '.join(bins)} |\n|---|{'---|' * len(bins)}")
    for sequence in args.sequences:
        folder = args.run_dir / "trajectories"
        truth, altitude = translations(folder / f"{sequence}_{args.scenario}_gt.tum")
        estimate, _ = translations(folder / f"{sequence}_{args.scenario}_{args.method}.tum")
        cells = scale_by_altitude(truth, estimate, altitude, args.edges, args.slowest)
        print(f"| {sequence} | " + " | ".join("" if c is None else f"{c[0]:.2f} ({c[1]})" for c in cells) + " |")


if __name__ == "__main__":
    main()
