"""VIO windows: time reversal keeps frames, targets and IMU consistent."""

import numpy as np
import pytest

from duvio import geometry
from duvio.data.sync import IMU_INTERVALS_PER_FRAME, load_sequence
from duvio.data.windows import GYRO, inverse_motion, reverse_in_time
from duvio.inertial import InertialState, strapdown
from tests.conftest import T_CI, imu_state

PAIRS = 4


def _window(sequence, start: int):
    pairs = slice(start, start + PAIRS)
    frames = np.arange(PAIRS + 1)[:, None] + start  # stand-ins that show the order
    return frames, sequence.imu_windows()[pairs], sequence.relative_poses()[pairs], sequence.gyro_rotations()[pairs]


def test_reversing_twice_gives_the_window_back(noise_free_dataset):
    sequence = load_sequence(noise_free_dataset[0], 7)
    window = _window(sequence, 10)
    for original, twice in zip(window, reverse_in_time(*reverse_in_time(*window))):
        np.testing.assert_allclose(twice, original, atol=1e-12)
    frames, imu, target, _ = reverse_in_time(*window)
    assert frames[:, 0].tolist() == [14, 13, 12, 11, 10]
    np.testing.assert_array_equal(imu[0, 0, GYRO], -window[1][-1, -1, GYRO])  # last sample first, negated
    np.testing.assert_array_equal(imu[0, 0, 3:], window[1][-1, -1, 3:])  # specific force kept
    chained = geometry.chain(np.eye(4), geometry.vector_to_pose(target))[-1]
    forward = geometry.chain(np.eye(4), geometry.vector_to_pose(window[2]))[-1]
    np.testing.assert_allclose(chained, geometry.invert_pose(forward), atol=1e-9)


@pytest.mark.parametrize("start", [0, 12, 25])
def test_reversed_imu_integrates_to_the_reversed_motion(noise_free_dataset, start):
    root, generated = noise_free_dataset
    sequence, truth = load_sequence(root, 7), generated[7]
    _, imu, _, gyro_rotation = reverse_in_time(*_window(sequence, start))
    samples = np.concatenate([imu[0], *(w[1:] for w in imu[1:])])  # neighbours share an end sample
    grid_s = (sequence.imu_timestamps_ns - truth.base_ns) / 1e9
    window_s = grid_s[IMU_INTERVALS_PER_FRAME * start : IMU_INTERVALS_PER_FRAME * (start + PAIRS) + 1]
    times = window_s[-1] - window_s[::-1]  # the reversed clock runs forward from the window's end
    end = imu_state(truth.trajectory, window_s[-1])
    initial = InertialState(end.rotation, -end.velocity, end.position)  # the same place, moving backwards
    states = strapdown(times, samples[:, GYRO], samples[:, 3:], initial)
    start_camera = geometry.make_pose(initial.rotation, initial.position) @ geometry.invert_pose(T_CI)
    end_camera = geometry.make_pose(states.rotation[-1], states.position[-1]) @ geometry.invert_pose(T_CI)
    integrated = geometry.relative_pose(start_camera, end_camera)
    true_poses = truth.trajectory.poses(window_s[::IMU_INTERVALS_PER_FRAME])  # the frames' poses, not interpolated
    error = geometry.relative_pose(geometry.relative_pose(true_poses[-1], true_poses[0]), integrated)
    assert np.linalg.norm(error[:3, 3]) < 1e-3 and geometry.rotation_angle(error[:3, :3]) < np.radians(0.02)
    gyro_chain = geometry.chain(np.eye(4), geometry.vector_to_pose(np.hstack([np.zeros_like(gyro_rotation), gyro_rotation])))
    assert geometry.rotation_angle(gyro_chain[-1, :3, :3].T @ integrated[:3, :3]) < np.radians(0.02)


def test_inverse_motion_undoes_a_motion():
    motion = np.array([[0.1, -0.02, 0.03, 0.01, -0.2, 0.3]])
    both = geometry.vector_to_pose(motion)[0] @ geometry.vector_to_pose(inverse_motion(motion))[0]
    np.testing.assert_allclose(both, np.eye(4), atol=1e-12)
