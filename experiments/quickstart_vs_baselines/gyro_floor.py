"""How close a gyro can get to the reference rotation, per frame pair.

Prints, per sequence, the RMSE of the gyro-integrated rotation of each frame pair against the
per-frame reference (ground truth interpolated between its poses, what ``rot_rmse_deg`` scores) and
against the ground-truth poses themselves (chained over each interval between two of them, per
frame). The gap between the two is the reference's own interpolation error.

Usage: python experiments/quickstart_vs_baselines/gyro_floor.py [ROOT] [SEQUENCE ...]
"""

from __future__ import annotations

import sys

import numpy as np
from scipy.spatial.transform import Rotation

from duvio import geometry
from duvio.data.sync import load_sequence


def gyro_errors_deg(root: str, number: int) -> tuple[float, float]:
    """(per-frame RMSE against the interpolated reference, per-frame RMSE over ground-truth intervals)."""
    sequence = load_sequence(root, number, check_files=False)
    gyro = sequence.gyro_rotations()
    per_frame = np.linalg.norm(gyro - sequence.relative_poses()[:, geometry.ROTATION], axis=1)
    steps = geometry.vector_to_pose(np.hstack([np.zeros_like(gyro), gyro]))
    gt = np.flatnonzero(sequence.has_groundtruth)
    per_interval = []
    for i, j in zip(gt[:-1], gt[1:]):
        chained = np.linalg.multi_dot([np.eye(4), *steps[i:j]])[:3, :3]
        reference = geometry.relative_pose(sequence.poses[i], sequence.poses[j])[:3, :3]
        per_interval.append(Rotation.from_matrix(reference.T @ chained).magnitude() / (j - i))
    return float(np.degrees(np.sqrt(np.mean(per_frame**2)))), float(np.degrees(np.sqrt(np.mean(np.square(per_interval)))))


if __name__ == "__main__":
    root = sys.argv[1] if len(sys.argv) > 1 else "data/synthetic"
    numbers = [int(n) for n in sys.argv[2:]] or [1, 7]
    print("sequence  vs interpolated reference (deg/frame)  vs ground-truth poses (deg/frame)")
    for n in numbers:
        interpolated, groundtruth = gyro_errors_deg(root, n)
        print(f"     h{n:02d}  {interpolated:38.4f}  {groundtruth:33.4f}")
