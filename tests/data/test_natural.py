"""Natural photographs for the dehazer: disjoint sets, aligned shifted pairs, deterministic crops."""

import cv2
import numpy as np
import pytest

from duvio.data.natural import NATURAL_TEST, NATURAL_TRAIN, NaturalFrames, crop_pair, natural_photograph


def test_the_held_out_photographs_are_not_among_the_training_ones_and_all_load_as_grayscale():
    assert not set(NATURAL_TRAIN) & set(NATURAL_TEST)
    for name in (*NATURAL_TRAIN, *NATURAL_TEST):
        image = natural_photograph(name)
        assert image.ndim == 2 and image.dtype == np.uint8 and min(image.shape) >= 256, name
        assert image.std() > 10, f"{name} has content"


@pytest.mark.parametrize("size", [(256, 192), (640, 512)])
def test_the_second_crop_is_the_first_moved_by_a_shift_that_phase_correlation_finds(size):
    rng = np.random.default_rng(3)
    first, second = crop_pair(natural_photograph("gravel"), size, rng, max_shift=5.0)
    assert first.shape == second.shape == (size[1], size[0])
    window = cv2.createHanningWindow(size, cv2.CV_64F)
    (dx, dy), response = cv2.phaseCorrelate(first.astype(np.float64), second.astype(np.float64), window)
    assert response > 0.2, "the two crops show the same scene"
    assert 0.3 < np.hypot(dx, dy) <= 5.0 * np.sqrt(2) + 0.5, "moved by up to the largest shift, and moved"
    a = first[20:-20, 20:-20].astype(float)
    b = second[20:-20, 20:-20].astype(float)
    shifted = np.roll(second, (-round(dy), -round(dx)), (0, 1))[20:-20, 20:-20].astype(float)
    assert np.abs(shifted - a).mean() < 0.6 * np.abs(b - a).mean(), "undoing the found shift aligns them"


def test_items_are_a_function_of_seed_and_index_and_follow_the_synthetic_frames():
    frames = NaturalFrames(NATURAL_TRAIN, (128, 96), count=12, seed=4, next_frame=True, first_index=100)
    again = NaturalFrames(NATURAL_TRAIN, (128, 96), count=12, seed=4, next_frame=True, first_index=100)
    other = NaturalFrames(NATURAL_TRAIN, (128, 96), count=12, seed=5, next_frame=True, first_index=100)
    item = frames[10]
    assert item["frame"].shape == item["next_frame"].shape == (1, 96, 128)
    assert item["index"] == 110 and item["row"] == 10 and frames.names[item["sequence"]] == NATURAL_TRAIN[10 % len(NATURAL_TRAIN)]
    assert (item["frame"] == again[10]["frame"]).all()
    assert not (item["frame"] == other[10]["frame"]).all()
    assert len({frames.names[frames[i]["sequence"]] for i in range(len(frames))}) == len(NATURAL_TRAIN)
    with pytest.raises(ValueError, match="unknown natural photographs.*lena"):
        NaturalFrames(("lena",), (128, 96), 1)
