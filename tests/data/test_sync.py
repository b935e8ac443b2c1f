"""Synchronisation: the IMU grid, interpolated ground truth, dropped frames and fractions."""

import shutil
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from duvio import geometry
from duvio.data.aqualoc import ARCHAEO, HARBOR, GroundTruth, frame_track
from duvio.data.sync import (
    IMU_INTERVALS_PER_FRAME,
    IMU_WINDOW_SAMPLES,
    imu_grid,
    load_sequence,
    synchronize,
)
from duvio.errors import DataFormatError
from tests.conftest import FRAME_NS, T0_NS, hand_made_inputs


def test_grid_sample_10k_falls_on_frame_k_after_the_time_shift(tiny_dataset):
    root, _ = tiny_dataset
    sequence = load_sequence(root, 1)
    assert sequence.name == "h01"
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


def test_frames_outside_the_groundtruth_span_are_dropped_and_counted():
    # Ground truth from frame 3 to frame 15 of 20: 3 frames cut at the start, 4 at the end.
    sequence = synchronize("h99", *hand_made_inputs(gt=range(3, 16, 4)))
    np.testing.assert_array_equal(sequence.frame_rows, np.arange(3, 16))
    np.testing.assert_array_equal(sequence.timestamps_ns, T0_NS + np.arange(3, 16) * FRAME_NS)
    np.testing.assert_array_equal(np.flatnonzero(sequence.has_groundtruth), [0, 4, 8, 12])
    np.testing.assert_allclose(sequence.poses[:, 0, 3], np.arange(3, 16) * 0.05, atol=1e-12)  # interpolated at 1 m/s
    report = sequence.report
    assert (report.frames, report.dropped_frames, report.gt_poses, report.interpolated_poses) == (20, 7, 4, 9)
    assert report.imu_rows == 19 * 10 + 1 and sequence.name == "h99" and sequence.images.csv_path.name == "cam0.csv"
    assert report.imu_rate_hz == pytest.approx(200.0)
    assert report.duration_s == pytest.approx(19 * 0.05)


def test_frames_outside_the_imu_span_are_dropped_with_a_warning(caplog):
    with caplog.at_level("WARNING"):
        sequence = synchronize("h99", *hand_made_inputs(gt=range(0, 20), imu_from=2, imu_to=17))
    np.testing.assert_array_equal(sequence.frame_rows, np.arange(2, 18))
    assert sequence.report.dropped_frames == 4
    assert "h99: 4 of 20 frames dropped: outside the IMU's time span (imu.csv: 0.8 s); 16 frames kept" in caplog.text
    caplog.clear()
    with caplog.at_level("WARNING"):
        synchronize("h99", *hand_made_inputs(gt=range(2, 18)))
    assert caplog.text == "", "ground truth that starts late is usual and not warned about"


@pytest.mark.parametrize("shift_s", [0.0, 0.012])
def test_the_imu_is_resampled_on_the_shifted_frame_grid(shift_s):
    sequence = synchronize("h99", *hand_made_inputs(gt=range(0, 20, 5), shift_s=shift_s))
    frame_s = (sequence.timestamps_ns - T0_NS) / 1e9
    np.testing.assert_allclose(sequence.imu[::IMU_INTERVALS_PER_FRAME, 0], frame_s + shift_s, atol=1e-9)  # the gyro is the clock
    grid_s = (sequence.imu_timestamps_ns - T0_NS) / 1e9
    np.testing.assert_allclose(sequence.imu[:, :3], np.column_stack([grid_s, -2 * grid_s, np.full_like(grid_s, 0.1)]), atol=1e-9)
    np.testing.assert_allclose(sequence.imu[:, 3:], np.tile([0.0, 0.0, 9.81], (len(grid_s), 1)))
    assert sequence.num_frames == 16 and len(sequence.imu) == IMU_INTERVALS_PER_FRAME * 15 + 1


def test_groundtruth_of_unlisted_frames_and_too_few_frames_are_errors():
    images, imu, _, calibration = hand_made_inputs()
    unlisted = GroundTruth(Path("gt.txt"), np.array([0, 5, 25, 30]), np.zeros((4, 3)), np.tile([0.0, 0.0, 0.0, 1.0], (4, 1)))
    with pytest.raises(DataFormatError, match=r"gt.txt: frame 25 is not listed in cam0.csv"):
        frame_track(unlisted, images)
    assert synchronize("h99", *hand_made_inputs(gt=range(0, 20, 5), imu_from=14, imu_to=15)).num_frames == 2  # two are enough
    with pytest.raises(DataFormatError, match=r"cam0.csv: fewer than two frames lie inside both the ground truth \(gt.txt\) and the IMU \(imu.csv\)"):
        synchronize("h99", *hand_made_inputs(gt=range(0, 20, 5), imu_from=14, imu_to=14))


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


def test_the_head_of_a_sequence_keeps_every_array_in_step():
    sequence = synchronize("h99", *hand_made_inputs(gt=[0, 3, 4, 9, 14, 19]))
    half = sequence.head(0.5)
    assert half.num_frames == 10
    np.testing.assert_array_equal(half.timestamps_ns, sequence.timestamps_ns[:10])
    np.testing.assert_array_equal(half.imu_timestamps_ns, sequence.imu_timestamps_ns[: 10 * 9 + 1])
    np.testing.assert_array_equal(half.has_groundtruth, [True, False, False, True, True, False, False, False, False, True])
    assert half.path_length_m() == pytest.approx(9 * 0.05)
    assert sequence.head(1.0).num_frames == 20 and sequence.head(0.01).num_frames == 2
    for bad in (0.0, 1.5, -0.2):
        with pytest.raises(ValueError, match=f"fraction must be in \\(0, 1\\], got {bad}"):
            sequence.head(bad)


def _as_archaeological_site(harbor_root: Path, out: Path) -> Path:
    """h01 of a harbor dataset copied under the archaeological site's names (unprefixed, unpadded)."""
    names = {}
    for method in ("raw_archive_folder", "images_folder", "image_csv", "imu_csv", "mag_csv", "depth_csv"):
        names[getattr(HARBOR, method)(1)] = getattr(ARCHAEO, method)(1)
    for attribute in ("calibration_folder", "groundtruth_folder", "camera_yaml", "imu_camera_yaml", "imu_noise_yaml"):
        names[getattr(HARBOR, attribute)] = getattr(ARCHAEO, attribute)
    names.update({HARBOR.groundtruth_file(1, new): ARCHAEO.groundtruth_file(1, new) for new in (True, False)})
    site = out / ARCHAEO.folder
    for path in harbor_root.rglob("*"):
        parts = path.relative_to(harbor_root).parts
        if path.is_file() and (parts[0] in names or parts[0].startswith(HARBOR.prefix + "groundtruth")):
            if "sequence_07" in parts[0] or "sequence_07" in path.name:
                continue
            target = site.joinpath(*(names.get(part, part) for part in parts))
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(path, target)
    return site


def test_the_archaeological_site_reads_like_the_harbor_and_missing_frames_can_be_skipped(tiny_dataset, tmp_path):
    harbor = load_sequence(tiny_dataset[0], 1)
    site = _as_archaeological_site(tiny_dataset[0], tmp_path)
    archaeo = load_sequence(site, 1, ARCHAEO)
    assert archaeo.name == "a1" and archaeo.images.csv_path.name == "img_sequence_1.csv"
    np.testing.assert_allclose(archaeo.poses, harbor.poses)
    np.testing.assert_array_equal(archaeo.imu, harbor.imu)
    archaeo.images.paths()[4].unlink()
    with pytest.raises(DataFormatError, match=r"frame000004\.png: frame listed at .*img_sequence_1\.csv:6 is missing"):
        load_sequence(site, 1, ARCHAEO)
    assert load_sequence(site, 1, ARCHAEO, check_files=False).num_frames == archaeo.num_frames


def test_gyro_rotations_keep_full_precision_on_unix_time_stamps():
    """Recorders stamp in Unix nanoseconds (about 1.7e18 today, 3e18 in 2065): only the differences may matter."""
    from duvio.data.sync import camera_gyro_rotations, imu_grid

    frames = np.arange(6) * 50_000_000
    grid = imu_grid(frames)
    gyro = np.column_stack([0.3 * np.sin(np.arange(len(grid))), 0.2 * np.cos(np.arange(len(grid))), np.full(len(grid), 0.5)])
    T_cam_imu = np.eye(4)
    near_zero = camera_gyro_rotations(grid, gyro, T_cam_imu)
    for epoch in (1_700_000_000_000_000_000, 3_000_000_000_000_000_000):
        np.testing.assert_allclose(camera_gyro_rotations(grid + epoch, gyro, T_cam_imu), near_zero, rtol=1e-12, atol=1e-15)


def test_grid_intervals_round_the_rate_ratio_and_an_imu_slower_than_the_camera_is_named():
    """20 Hz frames: a 200 Hz IMU gives 10 intervals, a 20 Hz one 1; a 5 Hz one is refused with both rates."""
    from duvio.data.records import ImuData
    from duvio.data.sync import grid_intervals

    frames = np.arange(21, dtype=np.int64) * 50_000_000

    def imu(rate_hz: int) -> ImuData:
        stamps = np.arange(rate_hz + 1, dtype=np.int64) * (1_000_000_000 // rate_hz)  # one second
        return ImuData(Path("imu.csv"), stamps, np.zeros((len(stamps), 3)), np.zeros((len(stamps), 3)))

    assert (grid_intervals(frames, imu(200)), grid_intervals(frames, imu(20)), grid_intervals(frames, imu(30))) == (10, 1, 2)
    with pytest.raises(DataFormatError) as error:
        grid_intervals(frames, imu(5))
    assert str(error.value) == "imu.csv: the IMU (5.0 Hz) is slower than the camera (20.0 Hz)"


def test_a_100_hz_imu_gets_five_grid_intervals_per_frame_and_the_same_gyro_rotations():
    images, imu, truth, calibration = hand_made_inputs()
    at_200 = synchronize("h", images, imu, truth, calibration)
    half = type(imu)(imu.path, imu.timestamps_ns[::2], imu.gyro[::2], imu.accel[::2])
    at_100 = synchronize("h", images, half, truth, calibration)
    assert (at_200.imu_per_frame, at_100.imu_per_frame) == (10, 5)
    assert len(at_100.imu_timestamps_ns) == 5 * (len(at_100.timestamps_ns) - 1) + 1
    np.testing.assert_array_equal(at_100.imu_timestamps_ns, at_200.imu_timestamps_ns[::2])
    np.testing.assert_allclose(at_100.gyro_rotations(), at_200.gyro_rotations(), atol=1e-4)  # a gyro linear in time


def test_the_sequence_states_its_duration_and_imu_rate_in_seconds_and_hertz():
    sequence = synchronize("h", *hand_made_inputs())  # 20 frames at 20 Hz, a 200 Hz IMU over the same span
    assert sequence.report.duration_s == 0.95 and sequence.report.imu_rate_hz == pytest.approx(200.0, rel=1e-12)


def test_a_source_read_by_default_checks_that_every_listed_frame_is_on_disk(dataset_copy):
    from duvio.data.aqualoc import AqualocSource, locate_sequence
    from duvio.data.sync import read_synchronized

    files = locate_sequence(dataset_copy.parent, 7)
    (files.image_dir / "frame000003.png").unlink()
    with pytest.raises(DataFormatError, match="frame000003.png"):
        read_synchronized(AqualocSource(dataset_copy.parent, "harbor"), 7)
