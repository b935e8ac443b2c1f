"""Metrics against hand-worked examples, and TUM files."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from duvio import geometry
from duvio.data.trajectory_files import read_tum, write_tum
from duvio.evaluation.metrics import (
    align,
    ate_rmse,
    drift_pct,
    groundtruth_rpe,
    pose_metrics,
    rpe,
    subsequence_rmse,
    trajectory_metrics,
    umeyama_alignment,
)


def _line(n: int = 30, step: float = 0.1) -> np.ndarray:
    positions = np.column_stack([np.arange(n) * step, np.sin(np.arange(n) * 0.3), np.zeros(n)])
    rotations = Rotation.from_euler("z", np.linspace(0, 60, n)[:, None], degrees=True).as_matrix()
    return geometry.make_pose(rotations, positions)


def test_a_rigid_offset_gives_zero_ate_after_alignment():
    reference = _line()
    offset = geometry.make_pose(Rotation.from_euler("xyz", [10, -20, 35], degrees=True).as_matrix(), [1.0, -2.0, 0.5])
    assert ate_rmse(offset @ reference, reference) == pytest.approx(0.0, abs=1e-9)
    rotation, translation, scale = umeyama_alignment((offset @ reference)[:, :3, 3], reference[:, :3, 3])
    np.testing.assert_allclose(rotation, offset[:3, :3].T, atol=1e-9)


def test_a_known_drift_gives_the_expected_rpe_and_drift():
    reference = _line(n=11)
    extra = geometry.make_pose(Rotation.from_euler("z", 1.0, degrees=True).as_matrix(), [0.01, 0.0, 0.0])
    steps = geometry.consecutive_relative_poses(reference) @ extra
    estimate = geometry.chain(reference[0], steps)
    translation, rotation = rpe(estimate, reference)
    assert translation == pytest.approx(0.01, rel=1e-6)
    assert rotation == pytest.approx(1.0, rel=1e-6)
    assert drift_pct(reference, reference) == 0.0
    shifted = reference.copy()
    shifted[-1, 0, 3] += 0.5
    assert drift_pct(shifted, reference) == pytest.approx(100 * 0.5 / geometry.path_length(reference))


def test_groundtruth_rpe_scores_the_measured_poses_only():
    reference = _line(n=11)
    extra = geometry.make_pose(Rotation.from_euler("z", 1.0, degrees=True).as_matrix(), [0.0, 0.0, 0.0])
    estimate = geometry.chain(reference[0], geometry.consecutive_relative_poses(reference) @ extra)
    measured = np.array([0, 5, 10])
    assert groundtruth_rpe(estimate, reference, measured)[1] == pytest.approx(5.0, rel=1e-6)
    wobbly = estimate.copy()
    wobbly[[2, 7], 0, 3] += 0.3  # frames between measured poses
    assert groundtruth_rpe(wobbly, reference, measured) == pytest.approx(groundtruth_rpe(estimate, reference, measured))
    assert rpe(wobbly, reference)[0] > 0.1
    with pytest.raises(ValueError, match="two ground-truth frames"):
        groundtruth_rpe(estimate, reference, np.array([3]))


def test_subsequence_rmse_by_hand():
    reference = np.zeros((6, 6))
    estimate = np.zeros((6, 6))
    estimate[:2, 0] = 0.3  # first third: 0.3 m error in x
    estimate[2:4, 1] = 0.4  # second third: 0.4 m in y
    estimate[4:, 5] = np.radians(2.0)  # last third: 2 deg about z
    translation, rotation = subsequence_rmse(estimate, reference)
    np.testing.assert_allclose(translation, [0.3, 0.4, 0.0], atol=1e-12)
    np.testing.assert_allclose(rotation, [0.0, 0.0, 2.0], atol=1e-12)


def test_trajectory_metrics_of_the_truth_are_zero():
    reference = _line()
    relative = geometry.pose_to_vector(geometry.consecutive_relative_poses(reference))
    metrics = trajectory_metrics(relative, reference)
    assert metrics["ate_rmse_m"] == pytest.approx(0.0, abs=1e-9)
    assert max(metrics["trans_rmse_m"]) == pytest.approx(0.0, abs=1e-12)
    assert set(metrics) == {
        "trans_rmse_m", "rot_rmse_deg", "ate_rmse_m", "rpe_trans_m", "rpe_rot_deg", "gt_rpe_trans_m", "gt_rpe_rot_deg", "drift_pct"
    }
    assert metrics["gt_rpe_trans_m"] == pytest.approx(0.0, abs=1e-9)


def test_tum_round_trip(tmp_path):
    reference = _line()
    times = 1_528_000_000.0 + np.arange(len(reference)) * 0.05
    write_tum(tmp_path / "a.tum", times, reference)
    read_times, poses = read_tum(tmp_path / "a.tum")
    np.testing.assert_allclose(read_times, times, rtol=0, atol=1e-6)
    np.testing.assert_allclose(poses, reference, atol=1e-8)
    first = (tmp_path / "a.tum").read_text().splitlines()[0].split()
    assert len(first) == 8


def _straight(n: int, step: float = 0.1) -> np.ndarray:
    """Poses along x without rotation: relative motions are plain differences of positions."""
    return geometry.make_pose(np.repeat(np.eye(3)[None], n, axis=0), np.column_stack([np.arange(n) * step, np.zeros((n, 2))]))


def test_ate_by_hand_when_alignment_cannot_remove_the_error():
    # A square estimated 1.5 times too large: by symmetry the best rigid alignment is the identity,
    # and every corner is off by 0.5 * sqrt(2).
    corners = np.array([[1.0, 1.0, 0.0], [-1.0, 1.0, 0.0], [-1.0, -1.0, 0.0], [1.0, -1.0, 0.0]])
    reference = geometry.make_pose(np.repeat(np.eye(3)[None], 4, axis=0), corners)
    estimate = geometry.make_pose(np.repeat(np.eye(3)[None], 4, axis=0), 1.5 * corners)
    assert ate_rmse(estimate, reference) == pytest.approx(0.5 * np.sqrt(2.0), rel=1e-9)
    # Heights off the plane in a checkerboard, the centre exact: no rigid motion can remove them
    # (uncorrelated with x, y and 1), and the RMSE (0.3 * sqrt(4/5)) is not the mean error (0.24).
    points = np.vstack([corners, np.zeros(3)])
    reference = geometry.make_pose(np.repeat(np.eye(3)[None], 5, axis=0), points)
    lifted = reference.copy()
    lifted[:, 2, 3] = [0.3, -0.3, 0.3, -0.3, 0.0]
    assert ate_rmse(lifted, reference) == pytest.approx(0.3 * np.sqrt(4 / 5), rel=1e-9)


def test_rpe_over_several_frames_is_the_rmse_of_the_motion_errors():
    reference = _straight(8)
    offsets = np.array([0.0, 0.1, 0.0, 0.3, 0.0, 0.0, 0.2, 0.0])  # position error of each frame along x
    estimate = reference.copy()
    estimate[:, 0, 3] += offsets
    for delta in (1, 2, 3):
        errors = offsets[delta:] - offsets[:-delta]
        translation, rotation = rpe(estimate, reference, delta=delta)
        assert translation == pytest.approx(np.sqrt(np.mean(errors**2)), rel=1e-9)
        assert translation != pytest.approx(np.mean(np.abs(errors)), rel=1e-3)
        assert rotation == pytest.approx(0.0, abs=1e-9)
    turned = reference.copy()
    angles = np.radians([0.0, 1.0, 0.0, 3.0, 0.0, 0.0, 0.0, 0.0])
    turned[:, :3, :3] = Rotation.from_euler("z", angles[:, None]).as_matrix()
    _, rotation = rpe(turned, _straight(8), delta=2)
    expected = np.degrees(np.sqrt(np.mean((angles[2:] - angles[:-2]) ** 2)))
    assert rotation == pytest.approx(expected, rel=1e-9)


def test_trajectory_metrics_score_the_measured_frames_they_are_given():
    reference = _straight(11)
    steps = geometry.pose_to_vector(geometry.consecutive_relative_poses(reference))
    steps[2, 0] += 0.05  # frame 2 -> 3 moves too far, 3 -> 4 too little: only frames 3 are off
    steps[3, 0] -= 0.05
    everything = trajectory_metrics(steps, reference)
    measured = trajectory_metrics(steps, reference, groundtruth_frames=np.array([0, 5, 10]))
    assert measured["gt_rpe_trans_m"] == pytest.approx(0.0, abs=1e-12)  # frame 3 is not measured
    assert everything["gt_rpe_trans_m"] == pytest.approx(everything["rpe_trans_m"])
    assert everything["rpe_trans_m"] == pytest.approx(np.sqrt(2 * 0.05**2 / 10), rel=1e-9)
    assert measured["rpe_trans_m"] == everything["rpe_trans_m"]
    np.testing.assert_allclose(everything["trans_rmse_m"], [0.05 * np.sqrt(2 / 4), 0.0, 0.0], atol=1e-12)  # steps 0-3, 4-6, 7-9
    assert everything["ate_rmse_m"] > 0.0
    assert everything["drift_pct"] == pytest.approx(0.0, abs=1e-9)


def test_alignment_never_mirrors_the_estimate():
    # A mirror image (z -> -z) of a non-planar path: the best reflection would fit it exactly,
    # a proper rotation cannot, so ATE stays above zero.
    reference = _line()
    reference[:, 2, 3] = np.cos(np.arange(len(reference)) * 0.4)
    mirrored = reference.copy()
    mirrored[:, 2, 3] *= -1.0
    rotation, _, _ = umeyama_alignment(mirrored[:, :3, 3], reference[:, :3, 3])
    assert np.linalg.det(rotation) == pytest.approx(1.0)
    assert ate_rmse(mirrored, reference) > 0.1


def test_two_measured_frames_are_enough_and_a_standing_reference_has_no_drift():
    reference = _straight(6)
    steps = geometry.pose_to_vector(geometry.consecutive_relative_poses(reference))
    steps[:, 0] *= 1.1  # 10 % too far
    metrics = trajectory_metrics(steps, reference, groundtruth_frames=np.array([0, 5]))
    assert metrics["gt_rpe_trans_m"] == pytest.approx(0.05, rel=1e-9)  # 0.5 m measured, 0.55 m estimated
    assert metrics["drift_pct"] == pytest.approx(10.0, rel=1e-9)
    with pytest.raises(ValueError, match="^groundtruth_rpe needs at least two ground-truth frames$"):
        groundtruth_rpe(reference, reference, np.array([2]))
    standing = geometry.make_pose(np.repeat(np.eye(3)[None], 4, axis=0), np.zeros((4, 3)))
    assert np.isnan(drift_pct(standing, standing))
    moved = standing.copy()
    moved[-1, 0, 3] = 0.2
    assert np.isnan(drift_pct(moved, standing)), "no path, no percentage (not infinity)"


def test_sim3_alignment_undoes_scale_and_se3_cannot():
    reference = _line()
    reference[:, 2, 3] = np.cos(np.arange(len(reference)) * 0.4)
    offset = geometry.make_pose(Rotation.from_euler("xyz", [10, -20, 35], degrees=True).as_matrix(), [1.0, -2.0, 0.5])
    copy = offset @ reference
    copy[:, :3, 3] *= 0.4  # a monocular system's scale
    rotation, translation, scale = umeyama_alignment(copy[:, :3, 3], reference[:, :3, 3], with_scale=True)
    assert scale == pytest.approx(2.5, rel=1e-9)
    np.testing.assert_allclose(scale * copy[:, :3, 3] @ rotation.T + translation, reference[:, :3, 3], atol=1e-9)
    assert ate_rmse(copy, reference, "sim3") == pytest.approx(0.0, abs=1e-9) and ate_rmse(copy, reference, "se3") > 0.1
    metrics = pose_metrics(copy, reference, alignment="sim3")
    assert max(metrics["trans_rmse_m"]) < 1e-9 and metrics["rpe_trans_m"] < 1e-9 and metrics["drift_pct"] < 1e-7
    assert pose_metrics(copy, reference, alignment="se3")["rpe_trans_m"] > 0.01
    assert ate_rmse(offset @ reference, reference, "none") > 1.0
    with pytest.raises(ValueError, match="unknown alignment 'affine'"):
        ate_rmse(copy, reference, "affine")


def test_alignment_is_rigid_unless_asked_to_scale():
    """A copy at twice the size, turned and moved: by default SE(3) (scale 1, the size error stays), Sim(3) on request."""
    rng = np.random.default_rng(3)
    reference = geometry.make_pose(Rotation.random(20, random_state=4).as_matrix(), rng.normal(size=(20, 3)))
    turn = geometry.make_pose(Rotation.from_euler("z", 30, degrees=True).as_matrix(), np.array([1.0, -2.0, 0.5]))
    copy = turn @ reference
    copy[:, :3, 3] *= 2.0
    assert umeyama_alignment(copy[:, :3, 3], reference[:, :3, 3])[2] == 1.0
    assert umeyama_alignment(copy[:, :3, 3], reference[:, :3, 3], with_scale=True)[2] == pytest.approx(0.5)
    np.testing.assert_array_equal(align(copy, reference), align(copy, reference, "se3"))
    assert ate_rmse(align(copy, reference, "sim3"), reference, "none") < 1e-9 < ate_rmse(align(copy, reference), reference, "none")


def test_pose_metrics_take_the_alignment_and_the_motions_they_are_given():
    """A jitter on every odd frame: each consecutive motion is wrong, every two-frame motion right;
    a rigidly moved copy has ATE 0 after SE(3) alignment only."""
    reference = np.tile(np.eye(4), (9, 1, 1))
    reference[:, 0, 3] = 0.1 * np.arange(9)
    jittered = reference.copy()
    jittered[1::2, 1, 3] += 0.01
    every_other = (np.arange(0, 8, 2), np.arange(2, 9, 2))
    assert pose_metrics(jittered, reference)["rpe_trans_m"] == pytest.approx(0.01)
    assert pose_metrics(jittered, reference, rpe_motions=every_other)["rpe_trans_m"] < 1e-12
    moved = geometry.make_pose(np.eye(3), np.array([0.0, 0.0, 1.0])) @ reference
    assert pose_metrics(moved, reference)["ate_rmse_m"] < 1e-12
    assert pose_metrics(moved, reference, alignment="none")["ate_rmse_m"] == pytest.approx(1.0)
