"""Trajectory plots: the aligned estimates over the ground truth, and a path coloured by its error."""

from __future__ import annotations

import numpy as np
from matplotlib.collections import LineCollection

from duvio.visualization import plot_trajectories


def _poses(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    poses = np.tile(np.eye(4), (len(x), 1, 1))
    poses[:, 0, 3], poses[:, 1, 3] = x, y
    return poses


def test_the_error_coloured_path_carries_each_segments_position_error():
    t = np.linspace(0, 1, 11)
    reference = _poses(t, np.zeros_like(t))
    late = _poses(t, 0.1 * t)  # drifts sideways: 0 m at the start, 0.1 m at the end
    other = _poses(t, -0.5 * np.ones_like(t))
    figure = plot_trajectories(reference, {"other": other, "late": late}, "h01", coloured="late")
    left, right = figure.axes[:2]
    assert [line.get_label() for line in left.lines] == ["ground truth", "other", "late"]
    np.testing.assert_allclose(left.lines[2].get_ydata(), 0.1 * t)
    (path,) = [c for c in right.collections if isinstance(c, LineCollection)]
    np.testing.assert_allclose(path.get_array(), 0.1 * (t[:-1] + t[1:]) / 2)  # the mean of each segment's ends
    np.testing.assert_allclose(np.stack(path.get_segments())[:, 0, 1], 0.1 * t[:-1])  # drawn where the estimate is
    assert figure.axes[2].get_ylabel() == "position error (m)" and right.get_title() == "late: position error"
    default = plot_trajectories(reference, {"other": other, "late": late}, "h01")
    assert default.axes[1].get_title() == "other: position error"  # the first estimate by default
