"""The AQUALOC reader on generated data: layout, format quirks, and every bad-input case."""

import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from duvio.data import aqualoc
from duvio.data.aqualoc import HARBOR
from duvio.data.sync import load_sequence
from duvio.errors import DataFormatError


def _raw(root: Path, number: int) -> Path:
    return root / HARBOR.raw_archive_folder(number) / "raw_data"


def _edit_line(path: Path, line_no: int, new: str) -> None:
    lines = path.read_text().splitlines()
    lines[line_no - 1] = new
    path.write_text("\n".join(lines) + "\n")


def test_locates_every_file_of_the_layout(tiny_dataset):
    root, _ = tiny_dataset
    files = aqualoc.locate_sequence(root.parent, 7)  # the parent of Harbor_sites_sequences works too
    assert files.image_csv.name == "harbor_img_sequence_07.csv"
    assert files.image_dir.name == "harbor_images_sequence_07"
    assert files.imu_csv.name == "harbor_imu_sequence_07.csv"
    assert files.groundtruth.name == "new_harbor_colmap_traj_sequence_07.txt"
    assert files.camera_yaml.parent.name == "harbor_calibration_files"
    assert files.mag_csv is not None and files.depth_csv is not None
    assert aqualoc.available_sequences(root) == [1, 7]


def test_headers_are_exactly_aqualocs(tiny_dataset):
    root, _ = tiny_dataset
    assert (_raw(root, 1) / "harbor_img_sequence_01.csv").read_text().splitlines()[0] == "#timestamp [ns], frame_id"
    imu_lines = (_raw(root, 1) / "harbor_imu_sequence_01.csv").read_text().splitlines()
    assert imu_lines[0].startswith("#timestamp [ns],w_RS_S_x [rad s^-1]")
    assert "e+" in imu_lines[1] or "e-" in imu_lines[1]  # exponent notation


def test_reads_calibration_and_noise(tiny_dataset):
    root, _ = tiny_dataset
    files = aqualoc.locate_sequence(root, 1)
    calib = aqualoc.read_calibration(files.camera_yaml, files.imu_camera_yaml)
    assert calib.resolution == (640, 512)
    np.testing.assert_allclose(calib.intrinsics, [413.326, 413.702, 305.951, 259.444])
    assert calib.timeshift_cam_imu == pytest.approx(-0.0404)
    np.testing.assert_allclose(calib.T_cam_imu[:3, :3], [[-1, 0, 0], [0, 0, 1], [0, 1, 0]])
    assert aqualoc.read_imu_noise(files.imu_noise_yaml).update_rate == 200.0


def test_archives_extracted_into_one_folder_are_found(dataset_copy):
    merged = dataset_copy / "raw_data"
    for number in (1, 7):
        shutil.copytree(_raw(dataset_copy, number), merged, dirs_exist_ok=True)
        shutil.rmtree(dataset_copy / HARBOR.raw_archive_folder(number))
    assert load_sequence(dataset_copy, 7).num_frames > 2
    assert aqualoc.locate_sequence(dataset_copy, 1).image_csv.parent == merged


def test_prefers_new_groundtruth_and_falls_back_to_old(dataset_copy):
    gt_dir = dataset_copy / HARBOR.groundtruth_folder
    new = load_sequence(dataset_copy, 1)
    (gt_dir / HARBOR.groundtruth_file(1)).unlink()
    old = load_sequence(dataset_copy, 1)
    np.testing.assert_allclose(old.poses[:, :3, 3], 0.7 * new.poses[:, :3, 3], atol=1e-6)


def test_groundtruth_without_comment_lines_and_with_exponents(dataset_copy):
    path = dataset_copy / HARBOR.groundtruth_folder / HARBOR.groundtruth_file(1)
    before = aqualoc.read_groundtruth(path)
    rows = [line.split() for line in path.read_text().splitlines() if not line.startswith("#")]
    path.write_text("\n".join(" ".join(f"{float(v):.12e}" for v in row) for row in rows) + "\n")
    after = aqualoc.read_groundtruth(path)
    np.testing.assert_array_equal(after.frame_numbers, before.frame_numbers)
    np.testing.assert_allclose(after.positions, before.positions)


def test_groundtruth_with_a_repeated_frame_keeps_its_first_pose_and_refuses_one_that_goes_back(dataset_copy):
    path = dataset_copy / HARBOR.groundtruth_folder / HARBOR.groundtruth_file(1)
    before = aqualoc.read_groundtruth(path)
    lines = path.read_text().splitlines()
    row = next(i for i, line in enumerate(lines) if not line.startswith("#")) + 2  # the third pose
    again = lines[row].split()
    path.write_text("\n".join(lines[: row + 1] + [" ".join([again[0], "9", "9", "9", *again[4:]])] + lines[row + 1 :]) + "\n")
    after = aqualoc.read_groundtruth(path)
    np.testing.assert_array_equal(after.frame_numbers, before.frame_numbers)
    np.testing.assert_array_equal(after.positions, before.positions)
    lines = path.read_text().splitlines()
    path.write_text("\n".join(lines[: row + 1] + [lines[row - 1]] + lines[row + 2 :]) + "\n")  # the second pose again, after the third
    with pytest.raises(DataFormatError, match=rf"new_harbor_colmap_traj_sequence_01\.txt:{row + 2}: frame index \d+ goes back \(line {row + 1} has"):
        aqualoc.read_groundtruth(path)


# ----------------------------------------------------------------------------------------------
# Bad input: each case stops with an error naming the file and the place.


def test_missing_imu_file(dataset_copy):
    path = _raw(dataset_copy, 1) / HARBOR.imu_csv(1)
    path.unlink()
    with pytest.raises(DataFormatError, match=r"harbor_imu_sequence_01\.csv.*not found"):
        load_sequence(dataset_copy, 1)


def test_missing_sequence_names_the_expected_file(dataset_copy):
    with pytest.raises(DataFormatError, match=r"harbor_img_sequence_03\.csv not found"):
        load_sequence(dataset_copy, 3)


def test_image_csv_header_without_the_space(dataset_copy):
    path = _raw(dataset_copy, 1) / HARBOR.image_csv(1)
    _edit_line(path, 1, "#timestamp [ns],frame_id")
    with pytest.raises(DataFormatError, match=r"harbor_img_sequence_01\.csv:1: header"):
        load_sequence(dataset_copy, 1)


def test_imu_wrong_header(dataset_copy):
    path = _raw(dataset_copy, 1) / HARBOR.imu_csv(1)
    _edit_line(path, 1, "timestamp,gx,gy,gz,ax,ay,az")
    with pytest.raises(DataFormatError, match=r"harbor_imu_sequence_01\.csv:1: header"):
        load_sequence(dataset_copy, 1)


def test_imu_timestamps_that_go_back_are_refused_naming_the_line(dataset_copy):
    path = _raw(dataset_copy, 1) / HARBOR.imu_csv(1)
    lines = path.read_text().splitlines()
    _edit_line(path, 11, lines[8])  # line 11 has line 9's stamp
    with pytest.raises(DataFormatError, match=r"harbor_imu_sequence_01\.csv:11: timestamp \d+ goes back \(line 10 has \d+\)"):
        load_sequence(dataset_copy, 1)


def test_repeated_rows_and_stamps_keep_the_first_row_of_each_stamp(dataset_copy, caplog):
    """Real recorders write a row twice, or two samples under one stamp: the first is kept, with a warning."""
    expected = load_sequence(dataset_copy, 1)
    raw = _raw(dataset_copy, 1)
    for name, line_no in ((HARBOR.imu_csv(1), 11), (HARBOR.image_csv(1), 6)):
        lines = (raw / name).read_text().splitlines()
        (raw / name).write_text("\n".join(lines[:line_no] + [lines[line_no - 1]] + lines[line_no:]) + "\n")  # the row twice
    imu = raw / HARBOR.imu_csv(1)
    lines = imu.read_text().splitlines()
    stamp = lines[40].split(",")[0]
    imu.write_text("\n".join(lines[:41] + [stamp + ",9,9,9,9,9,9"] + lines[41:]) + "\n")  # another sample, same stamp
    again = load_sequence(dataset_copy, 1)
    np.testing.assert_array_equal(again.timestamps_ns, expected.timestamps_ns)
    np.testing.assert_array_equal(again.imu, expected.imu)
    np.testing.assert_array_equal(again.poses, expected.poses)
    warned = [r.getMessage() for r in caplog.records if "repeat the timestamp" in r.getMessage()]
    assert any("harbor_imu_sequence_01.csv: 2 rows" in m and "line 12" in m for m in warned), warned
    assert any("harbor_img_sequence_01.csv: 1 rows" in m and "line 7" in m for m in warned), warned


def test_stamps_in_seconds_where_nanoseconds_are_expected_are_refused_not_dropped(dataset_copy):
    path = _raw(dataset_copy, 1) / HARBOR.imu_csv(1)
    lines = path.read_text().splitlines()
    rows = [line.split(",", 1) for line in lines[1:]]
    path.write_text("\n".join([lines[0]] + [f"{int(stamp) / 1e9:.6f},{rest}" for stamp, rest in rows]) + "\n")
    with pytest.raises(DataFormatError, match=r"harbor_imu_sequence_01\.csv:3: \d+ of \d+ rows repeat the timestamp .* another unit"):
        load_sequence(dataset_copy, 1)


def test_two_frames_under_one_stamp_are_refused_naming_both_lines(dataset_copy):
    path = _raw(dataset_copy, 1) / HARBOR.image_csv(1)
    lines = path.read_text().splitlines()
    _edit_line(path, 6, lines[4].split(",")[0] + "," + lines[5].split(",")[1])  # frame 4 under frame 3's stamp
    with pytest.raises(DataFormatError, match=r"harbor_img_sequence_01\.csv:6: frame frame000004\.png has the timestamp \d+ of frame frame000003\.png \(line 5\)"):
        load_sequence(dataset_copy, 1)


def test_extra_named_columns_are_read_past(dataset_copy):
    expected = load_sequence(dataset_copy, 1)
    for name in (HARBOR.imu_csv(1), HARBOR.image_csv(1)):
        path = _raw(dataset_copy, 1) / name
        lines = path.read_text().splitlines()
        path.write_text("\n".join([lines[0] + ",temperature [degC]"] + [line + ",21.5" for line in lines[1:]]) + "\n")
    again = load_sequence(dataset_copy, 1)
    np.testing.assert_array_equal(again.timestamps_ns, expected.timestamps_ns)
    np.testing.assert_array_equal(again.imu, expected.imu)
    path = _raw(dataset_copy, 1) / HARBOR.imu_csv(1)
    lines = path.read_text().splitlines()
    _edit_line(path, 30, lines[29].split(",", 1)[0] + ",1,2,3,4,5")  # a row short of the IMU's seven columns
    with pytest.raises(DataFormatError, match=r"harbor_imu_sequence_01\.csv:30: expected at least 7 columns, got 6"):
        load_sequence(dataset_copy, 1)


def test_frame_timestamps_that_go_back_are_refused_naming_the_line(dataset_copy):
    path = _raw(dataset_copy, 1) / HARBOR.image_csv(1)
    lines = path.read_text().splitlines()
    stamp = lines[3].split(",")[0]
    _edit_line(path, 6, f"{stamp},frame000004.png")
    with pytest.raises(DataFormatError, match=r"harbor_img_sequence_01\.csv:6: timestamp \d+ goes back \(line 5 has"):
        load_sequence(dataset_copy, 1)


@pytest.mark.parametrize("bad", ["nan", "inf", "-inf", "abc"])
def test_non_finite_imu_value(dataset_copy, bad):
    path = _raw(dataset_copy, 1) / HARBOR.imu_csv(1)
    fields = path.read_text().splitlines()[19].split(",")
    fields[4] = bad
    _edit_line(path, 20, ",".join(fields))
    with pytest.raises(DataFormatError, match=r"harbor_imu_sequence_01\.csv:20: IMU value"):
        load_sequence(dataset_copy, 1)


def test_imu_gap(dataset_copy):
    path = _raw(dataset_copy, 1) / HARBOR.imu_csv(1)
    lines = path.read_text().splitlines()
    path.write_text("\n".join(lines[:100] + lines[110:]) + "\n")  # 10 samples (50 ms) missing
    with pytest.raises(DataFormatError, match=r"harbor_imu_sequence_01\.csv:101: IMU gap of 0\.05"):
        load_sequence(dataset_copy, 1)


def test_a_file_cut_in_the_middle_of_a_number_is_refused_naming_its_last_line(dataset_copy):
    path = _raw(dataset_copy, 1) / HARBOR.imu_csv(1)
    text = path.read_text()
    cut = text.rfind("e-0", 0, len(text) // 2) + len("e-0")  # "...e-01" cut to "...e-0", which still parses
    path.write_text(text[:cut])
    line = text[:cut].count("\n") + 1
    with pytest.raises(DataFormatError, match=rf"harbor_imu_sequence_01\.csv:{line}: the last line has no line end"):
        load_sequence(dataset_copy, 1)


def test_a_byte_order_mark_is_accepted(dataset_copy):
    expected = load_sequence(dataset_copy, 1)
    for path in (_raw(dataset_copy, 1) / HARBOR.image_csv(1), _raw(dataset_copy, 1) / HARBOR.imu_csv(1)):
        path.write_bytes(b"\xef\xbb\xbf" + path.read_bytes())
    again = load_sequence(dataset_copy, 1)
    np.testing.assert_array_equal(again.timestamps_ns, expected.timestamps_ns)
    np.testing.assert_array_equal(again.imu, expected.imu)


def test_frames_outside_the_imu_span_are_reported(dataset_copy, caplog):
    path = _raw(dataset_copy, 1) / HARBOR.imu_csv(1)
    lines = path.read_text().splitlines()
    path.write_text("\n".join(lines[: len(lines) // 2]) + "\n")  # the IMU ends half way
    with caplog.at_level("WARNING", logger="duvio.data.sync"):
        sequence = load_sequence(dataset_copy, 1)
    frames = len(aqualoc.read_image_csv(_raw(dataset_copy, 1) / HARBOR.image_csv(1), None, check_files=False).timestamps_ns)
    dropped = [r.getMessage() for r in caplog.records if "outside the IMU's time span" in r.getMessage()]
    assert len(dropped) == 1 and f"of {frames} frames dropped" in dropped[0]
    assert sequence.report.dropped_frames >= frames // 2 - 2


def test_frame_missing_on_disk(dataset_copy):
    (_raw(dataset_copy, 1) / HARBOR.images_folder(1) / "frame000007.png").unlink()
    with pytest.raises(DataFormatError, match=r"frame000007\.png: frame listed at .*harbor_img_sequence_01\.csv:9 is missing"):
        load_sequence(dataset_copy, 1)


def test_frame_unreadable_on_disk(dataset_copy):
    (_raw(dataset_copy, 1) / HARBOR.images_folder(1) / "frame000012.png").write_bytes(b"not a png")
    with pytest.raises(DataFormatError, match=r"frame000012\.png: .* not a readable PNG"):
        load_sequence(dataset_copy, 1)


def test_groundtruth_index_past_last_frame(dataset_copy):
    path = dataset_copy / HARBOR.groundtruth_folder / HARBOR.groundtruth_file(1)
    lines = path.read_text().splitlines()
    fields = lines[-1].split()
    fields[0] = "500.0"
    lines[-1] = " ".join(fields)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(DataFormatError, match=rf"new_harbor_colmap_traj_sequence_01\.txt:{len(lines)}: frame index 500 is past the last frame 35"):
        load_sequence(dataset_copy, 1)


def test_groundtruth_malformed_row(dataset_copy):
    path = dataset_copy / HARBOR.groundtruth_folder / HARBOR.groundtruth_file(1)
    _edit_line(path, 3, "10.0 1 2 3")
    with pytest.raises(DataFormatError, match=r"colmap_traj_sequence_01\.txt:3: expected 8 columns"):
        load_sequence(dataset_copy, 1)


@pytest.mark.parametrize(
    ("file", "key"),
    [
        ("harbor_camera_calib.yaml", "intrinsics"),
        ("harbor_camera_calib.yaml", "distortion_coeffs"),
        ("harbor_imu_camera_calib.yaml", "T_cam_imu"),
        ("harbor_imu_camera_calib.yaml", "timeshift_cam_imu"),
    ],
)
def test_calibration_missing_key(dataset_copy, file, key):
    path = dataset_copy / HARBOR.calibration_folder / file
    content = yaml.safe_load(path.read_text())
    del content["cam0"][key]
    path.write_text(yaml.safe_dump(content))
    with pytest.raises(DataFormatError, match=rf"{file}: missing key 'cam0\.{key}'"):
        load_sequence(dataset_copy, 1)


def test_calibration_wrong_shape(dataset_copy):
    path = dataset_copy / HARBOR.calibration_folder / "harbor_camera_calib.yaml"
    content = yaml.safe_load(path.read_text())
    content["cam0"]["intrinsics"] = [413.0, 413.0, 306.0]
    path.write_text(yaml.safe_dump(content))
    with pytest.raises(DataFormatError, match=r"harbor_camera_calib\.yaml: key 'cam0\.intrinsics' must be \(4,\)"):
        load_sequence(dataset_copy, 1)


def test_dataset_folder_missing(tmp_path):
    with pytest.raises(DataFormatError, match="does not exist"):
        load_sequence(tmp_path / "nowhere", 1)
