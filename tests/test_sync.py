"""Synchronisation: the IMU grid, interpolated ground truth, dropped frames and fractions."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from duvio import geometry
from duvio.data.sync import (
    IMU_INTERVALS_PER_FRAME,
    IMU_WINDOW_SAMPLES,
    imu_grid,
    load_sequence,
)


def test_grid_sample_10k_falls_on_frame_k_after_the_time_shift(tiny_dataset):
    root, _ = tiny_dataset
    sequence = load_sequence(root, 1)
    shift_ns = round(sequence.calibration.timeshift_cam_imu * 1e9)
    np.testing.assert_array_equal(sequence.imu_timestamps_ns[::IMU_INTERVALS_PER_FRAME], sequence.timestamps_ns + shift_ns)
    assert len(sequence.imu) == IMU_INTERVALS_PER_FRAME * (sequence.num_frames - 1) + 1


def test_imu_windows_share_their_end_samples(tiny_dataset):
    root, _ = tiny_dataset
    sequence = load_sequence(root, 7)
    windows = sequence.imu_windows()
    assert windows.shape == (sequence.num_frames - 1, IMU_WINDOW_SAMPLES, 6)
    np.testing.assert_array_equal(windows[:-1, -1], windows[1:, 0])
    np.testing.assert_array_equal(windows[3], sequence.imu[30:41])


def test_grid_has_equal_intervals():
    grid = imu_grid(np.array([0, 50_000_000, 100_000_002], dtype=np.int64))
    assert len(grid) == 21
    np.testing.assert_array_equal(grid[:11], np.arange(0, 50_000_001, 5_000_000))


def test_frames_outside_the_groundtruth_span_are_dropped_and_counted(tiny_dataset):
    root, generated = tiny_dataset
    sequence = load_sequence(root, 7)
    report = sequence.report
    # Ground truth every 5th frame of 36: the last pose is frame 35, so nothing is dropped at the
    # end; h07's preset drops 2 poses in a gap, which are interpolated.
    assert report.frames == 36
    assert report.dropped_frames == report.frames - sequence.num_frames
    assert report.interpolated_poses == int((~sequence.has_groundtruth).sum())
    assert report.gt_poses == int(sequence.has_groundtruth.sum())
    assert report.imu_rate_hz == pytest.approx(200.0, rel=1e-3)


def test_reader_returns_the_generators_trajectory(tiny_dataset):
    root, generated = tiny_dataset
    # h01 has ground truth every 5th frame; h07 also has a gap, bridged by a longer interpolation.
    for number, tolerance_m, tolerance_deg in ((1, 0.01, 0.5), (7, 0.05, 2.0)):
        sequence = load_sequence(root, number)
        truth = generated[number].trajectory.poses(generated[number].frame_times_s[sequence.frame_rows])
        position_error = np.linalg.norm(sequence.poses[:, :3, 3] - truth[:, :3, 3], axis=1)
        angle_error = Rotation.from_matrix(np.swapaxes(sequence.poses[:, :3, :3], 1, 2) @ truth[:, :3, :3]).magnitude()
        gt = sequence.has_groundtruth
        assert position_error[gt].max() < 1e-6 and angle_error[gt].max() < 1e-6
        assert position_error.max() < tolerance_m, f"interpolation error {position_error.max():.4f} m"
        assert np.degrees(angle_error.max()) < tolerance_deg


def test_relative_pose_targets_chain_back_to_the_trajectory(tiny_dataset):
    root, _ = tiny_dataset
    sequence = load_sequence(root, 7)
    targets = sequence.relative_poses()
    assert targets.shape == (sequence.num_frames - 1, 6)
    chained = [sequence.poses[0]]
    for step in geometry.vector_to_pose(targets):
        chained.append(chained[-1] @ step)
    np.testing.assert_allclose(np.stack(chained), sequence.poses, atol=1e-9)


def test_fraction_takes_the_head_of_the_sequence(tiny_dataset):
    root, _ = tiny_dataset
    sequence = load_sequence(root, 1)
    third = sequence.head(1 / 3)
    assert third.num_frames == round(sequence.num_frames / 3)
    assert len(third.imu) == IMU_INTERVALS_PER_FRAME * (third.num_frames - 1) + 1
    np.testing.assert_array_equal(third.poses, sequence.poses[: third.num_frames])
    with pytest.raises(ValueError, match="fraction"):
        sequence.head(0.0)
