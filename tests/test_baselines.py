"""The trivial answers: zero motion, the training split's mean motion with the gyro, raw IMU."""

import numpy as np
import pytest

from duvio.data.aqualoc import HARBOR
from duvio.data.sync import load_sequence
from duvio.evaluation.baselines import mean_motion, mean_translation, zero_motion
from duvio.geometry import ROTATION, TRANSLATION


def test_mean_motion_is_the_training_mean_translation_with_the_gyros_rotation(noise_free_dataset):
    root, _ = noise_free_dataset
    train, test = load_sequence(root, 7, HARBOR), load_sequence(root, 1, HARBOR)
    translation = mean_translation([train])
    np.testing.assert_allclose(translation, train.relative_poses()[:, TRANSLATION].mean(0))
    motion = mean_motion(test, translation)
    assert motion.shape == (test.num_frames - 1, 6)
    np.testing.assert_allclose(motion[:, TRANSLATION], np.broadcast_to(translation, (len(motion), 3)))
    np.testing.assert_array_equal(motion[:, ROTATION], test.gyro_rotations())  # tested against the truth in test_sync
    rotation_error = np.abs(motion[:, ROTATION] - test.relative_poses()[:, ROTATION]).max()
    assert rotation_error < 0.1 * np.abs(test.relative_poses()[:, ROTATION]).max()
    assert np.abs(zero_motion(test)).max() == 0.0 and zero_motion(test).shape == motion.shape


def test_mean_translation_pools_every_pair_of_every_sequence(noise_free_dataset):
    root, _ = noise_free_dataset
    a, b = load_sequence(root, 1, HARBOR), load_sequence(root, 7, HARBOR)
    pooled = np.concatenate([a.relative_poses(), b.relative_poses()])[:, TRANSLATION].mean(0)
    np.testing.assert_allclose(mean_translation([a, b]), pooled)
    with pytest.raises(ValueError, match="at least one"):
        mean_translation([])
