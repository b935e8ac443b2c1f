"""duvio-score's association: jittered and offset stamps pair as expected; a loose tolerance is warned about."""

from __future__ import annotations

import numpy as np
import pytest

from duvio.evaluation.score import Reference, associate, score

FRAMES_S = 100.0 + 0.05 * np.arange(40)  # 20 Hz


def test_jittered_stamps_pair_with_their_own_frame_and_offset_ones_with_none():
    jitter = np.random.default_rng(0).uniform(-0.004, 0.004, len(FRAMES_S))
    mine, theirs = associate(FRAMES_S + jitter, FRAMES_S)
    np.testing.assert_array_equal(mine, np.arange(40))
    np.testing.assert_array_equal(theirs, np.arange(40))
    sparse = FRAMES_S[::5] + 0.003  # keyframes: every 5th frame, 3 ms late
    mine, theirs = associate(sparse, FRAMES_S)
    np.testing.assert_array_equal(mine, np.arange(8))
    np.testing.assert_array_equal(theirs, np.arange(0, 40, 5))
    mine, _ = associate(FRAMES_S + 0.0096, FRAMES_S, max_diff_s=0.01)  # AQUALOC's IMU-clock shift left unapplied
    assert len(mine) == 40  # within the tolerance, so nothing refuses it ...
    mine, _ = associate(FRAMES_S + 0.03, FRAMES_S, max_diff_s=0.01)
    assert len(mine) == 0


def test_a_tolerance_of_half_the_frame_interval_or_more_is_warned_about(caplog):
    poses = np.tile(np.eye(4), (len(FRAMES_S), 1, 1))
    poses[:, 0, 3] = np.arange(len(FRAMES_S)) * 0.01
    reference = Reference("h99", FRAMES_S, poses, np.ones(len(FRAMES_S), dtype=bool))
    with caplog.at_level("WARNING", logger="duvio.evaluation.score"):
        metrics, pairs = score(FRAMES_S + 0.02, poses, reference, max_diff_s=0.025)
    assert pairs == 40 and "max-diff 0.025 s is half the ground truth's frame interval (0.0500 s) or more" in caplog.text
    assert metrics["ate_rmse_m"] == pytest.approx(0.0, abs=1e-12)
    caplog.clear()
    with caplog.at_level("WARNING", logger="duvio.evaluation.score"):
        score(FRAMES_S, poses, reference, max_diff_s=0.01)
    assert "max-diff" not in caplog.text
