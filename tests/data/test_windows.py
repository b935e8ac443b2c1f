"""VIO windows: time reversal keeps frames, targets and IMU consistent."""

import pickle

import numpy as np
import pytest
import torch

from duvio import geometry
from duvio.data.sync import IMU_INTERVALS_PER_FRAME, load_sequence, synchronize
from duvio.data.windows import (
    GYRO,
    Frames,
    PoseWindows,
    TrainingOrder,
    inverse_motion,
    reverse_in_time,
    window_starts,
)
from duvio.inertial import InertialState, strapdown
from tests.conftest import T_CI, hand_made_inputs, imu_state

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


def _hand_made_windows(tmp_path, **kwargs) -> tuple[PoseWindows, object, np.ndarray]:
    """Windows over a hand-made sequence whose ground truth starts at frame 3, so that cache rows
    (image CSV rows) and sequence frames differ; cached frame ``r`` is filled with the value ``r``."""
    sequence = synchronize("h99", *hand_made_inputs(frames=20, gt=[3, 4, 7, 8, 12, 19]))
    cache = np.arange(20, dtype=np.uint8)[:, None, None] * np.ones((1, 4, 6), dtype=np.uint8)
    np.save(tmp_path / "h99.npy", cache)
    return PoseWindows([sequence], [tmp_path / "h99.npy"], **kwargs), sequence, cache


def test_a_windows_frames_are_the_cached_frames_at_its_rows_in_time_order(tmp_path):
    windows, sequence, cache = _hand_made_windows(tmp_path, seq_len=6, stride=3, include_tail=True)
    assert windows.names == ["h99"]
    assert [(start, length) for _, start, length in windows.index] == [(0, 6), (3, 6), (6, 6), (9, 6), (14, 3)]  # 17 frames
    assert [start for _, start, _ in _hand_made_windows(tmp_path, seq_len=6, stride=3)[0].index] == [0, 3, 6, 9]
    for item, (_, start, length) in enumerate(windows.index):
        got = windows[item]
        rows = sequence.frame_rows[start : start + length]
        pairs = slice(start, start + length - 1)
        assert got["frames"].shape == (length, 1, 4, 6) and got["frames"].dtype == torch.uint8
        np.testing.assert_array_equal(got["frames"][:, 0].numpy(), cache[rows])
        assert got["frames"][:, 0, 0, 0].tolist() == list(range(3 + start, 3 + start + length))
        assert {got[k].dtype for k in ("imu", "target", "gyro_rotation")} == {torch.float32}
        np.testing.assert_allclose(got["imu"].numpy(), sequence.imu_windows()[pairs], rtol=1e-6)
        np.testing.assert_allclose(got["target"].numpy(), sequence.relative_poses()[pairs], atol=1e-7)
        np.testing.assert_allclose(got["gyro_rotation"].numpy(), sequence.gyro_rotations()[pairs], atol=1e-7)
        np.testing.assert_array_equal(got["measured"].numpy(), sequence.has_groundtruth[start : start + length])
        assert (got["sequence"], got["start"], got["window"]) == (0, start, item)
    backwards = windows[(1, True)]  # frames 6 to 11
    assert backwards["frames"][:, 0, 0, 0].tolist() == [11, 10, 9, 8, 7, 6]
    assert backwards["measured"].tolist() == [False, False, False, True, True, False]
    np.testing.assert_allclose(backwards["target"].numpy(), inverse_motion(sequence.relative_poses()[3:8])[::-1], atol=1e-7)
    turns = np.hstack([np.zeros((5, 3)), sequence.gyro_rotations()[3:8]])
    np.testing.assert_allclose(backwards["gyro_rotation"].numpy(), inverse_motion(turns)[::-1, 3:], atol=1e-7)
    assert {backwards[k].dtype for k in ("imu", "target", "gyro_rotation")} == {torch.float32}


def test_windows_pickle_without_their_frames_and_read_them_through_a_memory_map(tmp_path):
    windows, _, cache = _hand_made_windows(tmp_path, seq_len=3, stride=1)
    windows[0]
    assert isinstance(windows.frames[0], np.memmap)
    copy = pickle.loads(pickle.dumps(windows))
    assert copy.frames._arrays is None and copy.frames.cache_paths == windows.frames.cache_paths
    np.testing.assert_array_equal(copy[2]["frames"].numpy(), windows[2]["frames"].numpy())


def test_window_starts_cover_a_sequence_with_shared_end_frames():
    assert window_starts(12, 5, 4, include_tail=True) == [(0, 5), (4, 5), (8, 4)]
    assert window_starts(13, 5, 4, include_tail=True) == [(0, 5), (4, 5), (8, 5)]
    assert window_starts(3, 5, 4, include_tail=True) == [(0, 3)]
    assert window_starts(3, 5, 4) == [] and window_starts(1, 5, 4, include_tail=True) == []
    assert window_starts(2, 5, 4, include_tail=True) == [(0, 2)]
    assert window_starts(12, 5, 2) == [(0, 5), (2, 5), (4, 5), (6, 5)]
    assert window_starts(12, 5, 2, include_tail=True) == [(0, 5), (2, 5), (4, 5), (6, 5), (10, 2)]
    assert window_starts(5, 2, 1) == [(0, 2), (1, 2), (2, 2), (3, 2)] == window_starts(5, 2, 1, include_tail=True)
    for seq_len, stride in ((1, 1), (5, 0)):
        with pytest.raises(ValueError, match=f"seq_len must be >= 2 and stride >= 1, got {seq_len} and {stride}"):
            window_starts(10, seq_len, stride)


def test_the_training_order_is_a_function_of_seed_and_epoch(tmp_path):
    windows, _, _ = _hand_made_windows(tmp_path, seq_len=3, stride=1)
    order = TrainingOrder(windows, seed=4, time_reversal=0.5)
    first, second = list(order), list(order)
    assert order.next_epoch == 2 and first != second
    assert sorted(i for i, _ in first) == list(range(len(windows)))
    order.set_epoch(0)  # ignored: Lightning's count is not the sampler's
    resumed = TrainingOrder(windows, seed=4, time_reversal=0.5, start_epoch=1)
    assert list(resumed) == second
    flips = [r for epoch in range(20) for _, r in TrainingOrder(windows, seed=epoch, time_reversal=0.25)]
    assert 0.15 < np.mean(flips) < 0.35
    plain = list(TrainingOrder(windows, seed=4))
    assert all(isinstance(i, int) for i in plain) and plain == [i for i, _ in first]
    ranks = [list(TrainingOrder(windows, seed=4, num_replicas=2, rank=r)) for r in (0, 1)]
    assert set(ranks[0]) | set(ranks[1]) == set(range(len(windows)))
    def order_of(seed: int) -> list[int]:
        return list(TrainingOrder(windows, seed=seed))

    assert order_of(4) != sorted(order_of(4)) and order_of(4) != order_of(5) and order_of(4) == order_of(4)
    assert all(reverse for _, reverse in TrainingOrder(windows, seed=0, time_reversal=1.0))
    with pytest.raises(ValueError, match=r"data.time_reversal is a probability in \[0, 1\], got 1.5"):
        TrainingOrder(windows, seed=0, time_reversal=1.5)


def test_single_frames_are_served_from_their_rows(tmp_path):
    _, _, cache = _hand_made_windows(tmp_path, seq_len=3, stride=1)
    frames = Frames(["h99"], [tmp_path / "h99.npy"], [np.array([2, 7, 11])])
    assert len(frames) == 3 and frames.names == ["h99"]
    item = frames[1]
    np.testing.assert_array_equal(item["frame"][0].numpy(), cache[7])
    assert (item["index"], item["sequence"], item["row"]) == (1, 0, 7)
