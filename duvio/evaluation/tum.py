"""TUM trajectory files (``t x y z qx qy qz qw``, seconds, camera-to-world), as evo reads them."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from duvio import geometry
from duvio.errors import DataFormatError, write_text_atomic

MIN_POSES = 2


def read_tum(path: Path, min_poses: int = MIN_POSES) -> tuple[np.ndarray, np.ndarray]:
    """Reads a TUM file -> (N,) times in seconds, (N, 4, 4) poses; ``#`` lines are skipped."""
    if not path.is_file():
        raise DataFormatError(f"{path}: trajectory file not found")
    rows = []
    for line_no, line in enumerate(path.read_text().splitlines(), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        try:
            values = [float(v) for v in line.split()]
        except ValueError:
            raise DataFormatError(f"{path}:{line_no}: not a number in {line!r}") from None
        if len(values) != 8 or not np.all(np.isfinite(values)):
            raise DataFormatError(f"{path}:{line_no}: expected 8 finite numbers 't x y z qx qy qz qw'")
        rows.append(values)
    if len(rows) < min_poses:
        raise DataFormatError(f"{path}: at least {min_poses} poses are needed, found {len(rows)}")
    array = np.array(rows)
    bad = np.flatnonzero(np.diff(array[:, 0]) <= 0)
    if bad.size:
        raise DataFormatError(f"{path}: timestamp {array[bad[0] + 1, 0]} does not increase")
    return array[:, 0], geometry.poses_from_quaternions(array[:, 1:4], array[:, 4:8])


def write_tum(path: Path, times_s: np.ndarray, poses: np.ndarray) -> None:
    """Writes (N,) times in seconds and (N, 4, 4) poses as a TUM file, atomically."""
    quat = geometry.quaternions_from_poses(poses)
    lines = [" ".join(f"{v:.9f}" for v in (t, *pose[:3, 3], *q)) for t, pose, q in zip(times_s, poses, quat)]
    write_text_atomic(path, "\n".join(lines) + "\n")
