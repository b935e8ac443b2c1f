"""The trivial answers: zero motion, the training split's mean motion with the gyro, raw IMU."""

import numpy as np
import pytest

from duvio import geometry
from duvio.data.aqualoc import HARBOR
from duvio.data.sync import load_sequence
from duvio.data.windows import mean_translation
from duvio.evaluation.baselines import (
    POSE_BASELINES,
    baseline_motions,
    imu_only,
    mean_motion,
    zero_motion,
)
from duvio.geometry import ROTATION, TRANSLATION


def test_mean_motion_is_the_training_mean_translation_with_the_gyros_rotation(noise_free_dataset):
    root, _ = noise_free_dataset
    train, test = load_sequence(root, 7, HARBOR), load_sequence(root, 1, HARBOR)
    translation = mean_translation([train.relative_poses()])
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
    np.testing.assert_allclose(mean_translation([a.relative_poses(), b.relative_poses()]), pooled)
    with pytest.raises(ValueError, match="^mean_motion needs at least one training sequence$"):
        mean_translation([])


def test_imu_only_tracks_the_truth_to_millimetres_on_an_exact_imu(noise_free_dataset, tiny_dataset):
    for number in (1, 7):
        exact = load_sequence(noise_free_dataset[0], number, HARBOR)
        estimate = geometry.chain(exact.poses[0], geometry.vector_to_pose(imu_only(exact)))
        measured = exact.has_groundtruth  # between them the reference is an interpolation
        error = np.linalg.norm(estimate[measured, :3, 3] - exact.poses[measured, :3, 3], axis=1).max()
        assert exact.path_length_m() > 0.3 and error < 1e-5, f"h0{number}: {error:.6f} m"
        noisy = load_sequence(tiny_dataset[0], number, HARBOR)
        drifting = geometry.chain(noisy.poses[0], geometry.vector_to_pose(imu_only(noisy)))
        assert np.linalg.norm(drifting[measured, :3, 3] - noisy.poses[measured, :3, 3], axis=1).max() > 1e-3


def test_the_registry_gives_every_baseline_with_what_it_needs(noise_free_dataset):
    test = load_sequence(noise_free_dataset[0], 1, HARBOR)
    statistics = {"mean_translation": np.array([0.01, -0.02, 0.03]), "survey_translation": np.array([0.02, 0.0, 0.0])}
    assert list(POSE_BASELINES) == ["zero_motion", "mean_motion", "imu_only", "survey_prior"]
    assert {name: b.needs for name, b in POSE_BASELINES.items()} == {
        "zero_motion": (), "mean_motion": ("mean_translation",), "imu_only": (), "survey_prior": ("survey_translation",)}
    motions = baseline_motions(test, statistics)
    np.testing.assert_array_equal(motions["survey_prior"], mean_motion(test, statistics["survey_translation"]))
    without_survey = baseline_motions(test, {"mean_translation": statistics["mean_translation"]})
    assert set(without_survey) == {"zero_motion", "mean_motion", "imu_only"}, "a baseline without its statistics is left out"
    np.testing.assert_array_equal(motions["mean_motion"], mean_motion(test, statistics["mean_translation"]))
    np.testing.assert_array_equal(motions["imu_only"], imu_only(test))
    np.testing.assert_array_equal(motions["zero_motion"], zero_motion(test))


class _TwoSources:
    """One dataset made of two: the surveys of one, the randomised motion of the other."""

    def __init__(self, *sources):
        self.by_number = {n: source for source in sources for n in source.available()}

    def available(self):
        return sorted(self.by_number)

    def read(self, number, check_files=True):
        return self.by_number[number].read(number, check_files)


def test_the_survey_prior_is_the_mean_motion_of_the_training_surveys_alone(random_motion_dataset, noise_free_dataset):
    """h08 and up are randomised motion: a training split of h01, h07 (surveys) and h08, h09 takes the surveys' mean."""
    from duvio.config import DataConfig
    from duvio.data.aqualoc import AqualocSource
    from duvio.evaluation.baselines import survey_translation

    surveys, randomised = (AqualocSource(d[0], HARBOR.name) for d in (noise_free_dataset, random_motion_dataset))
    both = _TwoSources(surveys, randomised)
    poses = {n: load_sequence(root, n, HARBOR).relative_poses() for root, ns in ((noise_free_dataset[0], (1, 7)), (random_motion_dataset[0], (8, 9))) for n in ns}
    split = DataConfig(train_sequences=[1, 7, 8, 9])
    np.testing.assert_allclose(survey_translation(split, both), mean_translation([poses[1], poses[7]]))
    assert not np.allclose(mean_translation([poses[n] for n in (1, 7, 8, 9)]), mean_translation([poses[1], poses[7]]))
    np.testing.assert_allclose(survey_translation(DataConfig(train_sequences=[8, 9]), both), mean_translation([poses[8], poses[9]]))
    assert survey_translation(DataConfig(train_sequences=[2, 4]), both) is None  # none of them in the dataset
