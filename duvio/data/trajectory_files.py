"""Trajectory files in the field's formats: read and checked, and TUM written (as evo reads it).

* ``tum``: ``t x y z qx qy qz qw`` per line, seconds (evo, ORB-SLAM3's ``CameraTrajectory.txt``);
* ``kitti``: 12 numbers per line, the 3 x 4 pose row by row, with the times (seconds, one per
  line) in a separate file;
* ``euroc``: CSV ``timestamp [ns], p_x, p_y, p_z, q_w, q_x, q_y, q_z[, ...]`` (the ASL
  ``state_groundtruth_estimate0`` layout; further columns are ignored).

Every reader returns (N,) strictly increasing times in seconds and (N, 4, 4) poses, and names the
file and line of anything it cannot use. A repeated timestamp keeps its first row (with a warning);
one that goes back is an error.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from duvio import geometry
from duvio.errors import DataFormatError, write_text_atomic

log = logging.getLogger(__name__)

FORMATS = ("tum", "kitti", "euroc")
MAX_REPEATED_FRACTION, MAX_REPEATED_ROWS = 0.1, 10
"""More rows than both of these repeating a timestamp is not a recorder's slip but a wrong clock unit
(seconds read as nanoseconds): refused, since dropping them would lose the data."""


def _rows(
    path: Path, columns: int, what: str, separator: str | None = None, at_least: bool = False, min_rows: int = 2
) -> tuple[np.ndarray, list[int]]:
    """(N, columns) numbers of a text file and their line numbers; ``#`` and empty lines are skipped."""
    if not path.is_file():
        raise DataFormatError(f"{path}: file not found")
    rows, line_nos = [], []
    for line_no, line in enumerate(path.read_text().splitlines(), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        fields = [f for f in line.split(separator) if f.strip()] if separator else line.split()
        if len(fields) < columns if at_least else len(fields) != columns:
            raise DataFormatError(f"{path}:{line_no}: expected {'at least ' if at_least else ''}{columns} columns ({what}), found {len(fields)}")
        try:
            values = [float(f) for f in fields[:columns]]
        except ValueError:
            raise DataFormatError(f"{path}:{line_no}: not a number in {line.strip()!r}") from None
        if not np.all(np.isfinite(values)):
            raise DataFormatError(f"{path}:{line_no}: not a finite number in {line.strip()!r}")
        rows.append(values)
        line_nos.append(line_no)
    if len(rows) < min_rows:
        raise DataFormatError(f"{path}: at least {min_rows} rows are needed, found {len(rows)}")
    return np.array(rows), line_nos


def increasing_rows(path: Path, times: np.ndarray, line_nos: list[int] | np.ndarray, what: str = "timestamp") -> np.ndarray:
    """The rows to keep: all, less the later rows of a repeated timestamp (real recorders write such rows;
    one warning gives their count, and the first of each is kept). Every reader of timed rows uses it.

    Raises:
        DataFormatError: a timestamp goes back, naming its line and the line before; or more than
            :data:`MAX_REPEATED_FRACTION` of the rows (and :data:`MAX_REPEATED_ROWS`) repeat one.
    """
    steps = np.diff(times)
    back = np.flatnonzero(steps < 0)
    if back.size:
        k = back[0] + 1
        raise DataFormatError(f"{path}:{line_nos[k]}: {what} {times[k].item()} goes back (line {line_nos[k - 1]} has {times[k - 1].item()})")
    repeated = np.flatnonzero(steps == 0) + 1
    if repeated.size > max(MAX_REPEATED_FRACTION * len(times), MAX_REPEATED_ROWS):
        raise DataFormatError(f"{path}:{line_nos[repeated[0]]}: {repeated.size} of {len(times)} rows repeat the {what} of the row "
                              f"before (more than {MAX_REPEATED_FRACTION:.0%}); are the stamps in another unit than the file's?")
    if repeated.size:
        log.warning(f"{path}: {repeated.size} rows repeat the {what} of the row before (the first at line {line_nos[repeated[0]]}); "
                    f"the first row of each {what} is kept")
    return np.delete(np.arange(len(times)), repeated)


def read_tum(path: Path, min_poses: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Reads a TUM file -> (N,) times in seconds, (N, 4, 4) poses; ``#`` lines are skipped, columns after
    the eighth (OpenVINS' covariances) ignored."""
    array, line_nos = _rows(Path(path), 8, "t x y z qx qy qz qw", at_least=True, min_rows=min_poses)
    array = array[increasing_rows(Path(path), array[:, 0], line_nos)]
    return array[:, 0], geometry.poses_from_quaternions(array[:, 1:4], array[:, 4:8])


def read_kitti(path: Path, times_path: Path) -> tuple[np.ndarray, np.ndarray]:
    """KITTI poses (3 x 4 row-major per line) with their times file (seconds, one per line)."""
    values, _ = _rows(path, 12, "a 3 x 4 pose, row by row")
    times, line_nos = _rows(times_path, 1, "a time in seconds")
    if len(times) != len(values):
        raise DataFormatError(f"{times_path}: {len(times)} times for the {len(values)} poses of {path}")
    keep = increasing_rows(times_path, times[:, 0], line_nos)
    matrices = values[keep].reshape(-1, 3, 4)
    return times[keep, 0], geometry.make_pose(matrices[:, :, :3], matrices[:, :, 3])


def read_euroc(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """EuRoC ASL CSV: nanosecond timestamps, position, quaternion ``w x y z`` (scalar first)."""
    values, line_nos = _rows(path, 8, "timestamp [ns], p_x, p_y, p_z, q_w, q_x, q_y, q_z", separator=",", at_least=True)
    values = values[increasing_rows(path, values[:, 0], line_nos)]
    times = values[:, 0] / 1e9
    quat_xyzw = values[:, [5, 6, 7, 4]]
    return times, geometry.poses_from_quaternions(values[:, 1:4], quat_xyzw)


def guess_format(path: Path) -> str:
    """``euroc`` for ``.csv`` files, else ``tum``."""
    return "euroc" if Path(path).suffix.lower() == ".csv" else "tum"


def read_estimate(path: Path, fmt: str | None = None, times_path: Path | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Reads an estimated trajectory in any of :data:`FORMATS` (default: from the extension)."""
    path = Path(path)
    fmt = fmt or guess_format(path)
    if fmt not in FORMATS:
        raise ValueError(f"unknown trajectory format {fmt!r}; known: {FORMATS}")
    if fmt == "kitti":
        if times_path is None:
            raise ValueError(f"{path}: KITTI poses carry no times: give the times file (--times)")
        return read_kitti(path, Path(times_path))
    if fmt == "euroc":
        return read_euroc(path)
    return read_tum(path)


NANOSECOND_STAMPS_S = 1e11
"""A stamp above this many seconds (the year 5138) is read as nanoseconds by :func:`stamps_in_seconds`."""

STAMP_UNITS = ("auto", "s", "ns")


def stamps_in_seconds(times: np.ndarray, unit: str = "auto") -> tuple[np.ndarray, str]:
    """Times in ``unit`` -> seconds, and the unit taken: ``auto`` takes nanoseconds where the first stamp
    is above :data:`NANOSECOND_STAMPS_S` (ORB-SLAM3's EuRoC-style TUM files), else seconds."""
    if unit not in STAMP_UNITS:
        raise ValueError(f"stamp unit {unit!r}: expected one of {', '.join(STAMP_UNITS)}")
    if unit == "auto":
        unit = "ns" if len(times) and times[0] > NANOSECOND_STAMPS_S else "s"
    return (times / 1e9 if unit == "ns" else times), unit


def write_tum(path: Path, times_s: np.ndarray, poses: np.ndarray) -> None:
    """Writes (N,) times in seconds (ns resolution) and (N, 4, 4) poses (12 decimals) as a TUM file, atomically."""
    quat = geometry.quaternions_from_poses(poses)
    lines = [f"{t:.9f} " + " ".join(f"{v:.12f}" for v in (*pose[:3, 3], *q)) for t, pose, q in zip(times_s, poses, quat)]
    write_text_atomic(path, "\n".join(lines) + "\n")
