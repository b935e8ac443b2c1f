"""duvio-score's association: jittered and offset stamps pair as expected; a loose tolerance is warned about."""

from __future__ import annotations

import numpy as np
import pytest

from duvio import geometry
from duvio.evaluation.metrics import delta_pairs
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


def test_measured_pose_rpe_is_taken_between_the_measured_poses_the_estimate_spans_and_nan_below_two():
    """Every 10th pose measured; an estimate 0.01 m off at every odd pose (none measured) scores
    0 between measured poses; one that spans a single measured pose has no such RPE (NaN), the rest as usual."""
    poses = np.tile(np.eye(4), (len(FRAMES_S), 1, 1))
    poses[:, 0, 3] = np.arange(len(FRAMES_S)) * 0.01
    measured = np.arange(len(FRAMES_S)) % 10 == 0
    reference = Reference("h99", FRAMES_S, poses, measured)
    off = poses.copy()
    off[1::2, 1, 3] += 0.01
    metrics, _ = score(FRAMES_S, off, reference)
    assert metrics["gt_rpe_trans_m"] == pytest.approx(0.0, abs=1e-12) and metrics["rpe_trans_m"] == pytest.approx(0.01)
    short, pairs = score(FRAMES_S[12:19], off[12:19], reference)  # frames 12-18: none measured
    assert pairs == 7 and np.isnan(short["gt_rpe_trans_m"]) and np.isnan(short["gt_rpe_rot_deg"]) and short["rpe_trans_m"] == pytest.approx(0.01)


def test_the_euroc_exports_body_frame_imu_clock_ground_truth_scores_zero_against_both_layouts(tiny_dataset, tmp_path):
    """What VINS-Mono or OpenVINS write (body poses on the IMU clock), here the export's own ground truth."""
    import json

    from duvio.cli.score import main
    from duvio.data.export import export_degraded
    from duvio.data.sync import load_sequence
    from duvio.data.trajectory_files import write_tum

    export = export_degraded(tiny_dataset[0], 1, tmp_path / "h01", "original", progress=False, fmt="euroc")
    estimate = export / "mav0" / "state_groundtruth_estimate0" / "data.csv"
    shift = load_sequence(tiny_dataset[0], 1).calibration.timeshift_cam_imu  # t_imu = t_cam + shift

    def scores(*args: str) -> dict:
        main([str(estimate), "--frame", "body", *args, "--out", str(tmp_path / "s")])
        return json.loads((tmp_path / "s" / "metrics.json").read_text())

    def ate(*args: str) -> float:
        return scores(*args)["ate_rmse_m"]

    assert ate("--gt", str(export)) < 1e-9  # one clock, the extrinsic from its sensor.yaml
    assert ate("--gt", str(export / "mav0")) < 1e-9
    # The export's ground truth holds the measured poses only (every 5th frame): a sparse estimate, as ORB-SLAM's
    # keyframes are. Over the associated poses, every metric of it is zero, whatever the delta.
    sequence = load_sequence(tiny_dataset[0], 1)
    assert len(estimate.read_text().splitlines()) - 1 < len(sequence.timestamps_ns) / 4
    third = f"{geometry.path_length(sequence.poses) / 3:.4f}"
    for delta in (("--delta", "1"), ("--delta", "2", "--delta-unit", "f"), ("--delta", third, "--delta-unit", "m"),
                  ("--delta", "0.5", "--delta-unit", "s")):
        got = scores("--gt", str(tiny_dataset[0]), "--sequence", "1", "--t-offset", f"{-shift}", *delta)  # onto the camera clock
        assert max(got["ate_rmse_m"], got["rpe_trans_m"], got["rpe_rot_deg"], got["drift_pct"], *got["trans_rmse_m"]) < 1e-6
        assert (got["rpe_delta"], got["rpe_delta_unit"]) == (float(delta[1]), delta[3] if len(delta) > 2 else "f")
    assert ate("--gt", str(tiny_dataset[0]), "--sequence", "1") > 1e-5  # without the offset: each pose pairs with the frame before
    main([str(estimate), "--frame", "body", "--gt", str(export), "--plot", str(tmp_path / "plots" / "score.png")])
    assert (tmp_path / "plots" / "score.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    write_tum(tmp_path / "gt.tum", sequence.timestamps_ns / 1e9, sequence.poses)
    with pytest.raises(SystemExit, match="--frame body needs the camera-IMU extrinsic: give a dataset folder"):
        main([str(estimate), "--frame", "body", "--gt", str(tmp_path / "gt.tum")])


def test_delta_pairs_follow_frames_metres_and_seconds_without_overlap():
    poses = np.tile(np.eye(4), (9, 1, 1))
    poses[:, 0, 3] = [0, 0.1, 0.3, 0.6, 0.6, 0.6, 1.0, 1.1, 1.3]  # a stop between frames 3 and 5
    times = 0.1 * np.arange(9)
    np.testing.assert_array_equal(np.stack(delta_pairs(poses, times, 3, "f"), axis=1), [[0, 3], [3, 6]])
    np.testing.assert_array_equal(np.stack(delta_pairs(poses, times, 0.3, "m"), axis=1), [[0, 2], [2, 3], [3, 6], [6, 8]])
    np.testing.assert_array_equal(np.stack(delta_pairs(poses, times, 0.2, "s"), axis=1), [[0, 2], [2, 4], [4, 6], [6, 8]])
    with pytest.raises(ValueError, match="a delta of 2 m is longer than the trajectory"):
        delta_pairs(poses, times, 2, "m")
    np.testing.assert_array_equal(np.stack(delta_pairs(poses, times, 8), axis=1), [[0, 8]])  # frames by default; one pair is enough
    step = 0.5 * (1 - 1e-9)  # a motion as long as the delta to within its rounding tolerance ends a pair
    np.testing.assert_array_equal(np.stack(delta_pairs(poses[:3], np.array([0.0, step, 2 * step]), 0.5, "s"), axis=1), [[0, 1], [1, 2]])
    for delta, unit, message in ((1.5, "f", "delta 1.5 f: expected a positive whole number"), (0, "f", "delta 0 f: expected a positive whole number"),
                                 (0.0, "m", "delta 0.0 m: expected a positive number"), (-1, "s", "delta -1 s: expected a positive number"),
                                 (1, "d", "delta unit 'd': expected one of f, m, s")):
        with pytest.raises(ValueError) as error:
            delta_pairs(poses, times, delta, unit)
        assert str(error.value) == message


def test_nanosecond_tum_stamps_are_read_as_nanoseconds_unless_told_otherwise(tmp_path, capsys):
    """ORB-SLAM3's EuRoC examples write TUM columns with nanosecond stamps."""
    import json

    from duvio.cli.score import main
    from duvio.data.trajectory_files import stamps_in_seconds, write_tum

    stamps = 1.5e9 + FRAMES_S  # Unix time
    poses = np.tile(np.eye(4), (len(stamps), 1, 1))
    poses[:, 0, 3] = np.linspace(0, 1, len(stamps))
    moved = poses.copy()
    moved[5:, 1, 3] = 0.02  # a 2 cm error from the sixth frame on
    write_tum(tmp_path / "gt.tum", stamps, poses)
    write_tum(tmp_path / "seconds.tum", stamps, moved)
    write_tum(tmp_path / "nanoseconds.tum", stamps * 1e9, moved)
    for name in ("seconds", "nanoseconds"):
        main([str(tmp_path / f"{name}.tum"), "--gt", str(tmp_path / "gt.tum"), "--out", str(tmp_path / name)])
    said = capsys.readouterr().out
    assert said.count("stamps read as nanoseconds") == 1
    first, second = (json.loads((tmp_path / name / "metrics.json").read_text()) for name in ("seconds", "nanoseconds"))
    assert first == second and first["ate_rmse_m"] > 0.005
    with pytest.raises(SystemExit, match="share 0 poses"):
        main([str(tmp_path / "nanoseconds.tum"), "--gt", str(tmp_path / "gt.tum"), "--stamps", "s"])
    assert stamps_in_seconds(FRAMES_S, "auto")[1] == "s" and stamps_in_seconds(FRAMES_S, "ns")[0][0] == pytest.approx(1e-7)
