"""The EuRoC ASL source: duvio's own EuRoC export reads back as the AQUALOC sequence it came from."""

from __future__ import annotations

import shutil
from dataclasses import replace

import numpy as np
import pytest

from duvio.data.cache import decode_frame
from duvio.data.euroc import EurocSource
from duvio.data.export import export_degraded
from duvio.data.sync import load_sequence, read_synchronized, synchronize
from duvio.errors import DataFormatError
from duvio.evaluation.metrics_file import load_metrics
from tests.conftest import hand_made_inputs, run_cli


@pytest.fixture(scope="module")
def exported(tiny_dataset, tmp_path_factory):
    """h01 of the tiny dataset in the EuRoC layout (clean frames)."""
    return export_degraded(tiny_dataset[0], 1, tmp_path_factory.mktemp("euroc") / "h01", "original", progress=False, fmt="euroc")


def test_the_export_reads_back_with_the_same_frames_imu_and_ground_truth(tiny_dataset, exported):
    original = load_sequence(tiny_dataset[0], 1)
    source = EurocSource(exported)
    assert source.available() == [1] and source.sequence_name(1) == "h01"
    copy = read_synchronized(source, 1)
    shift_ns = round(original.calibration.timeshift_cam_imu * 1e9)
    np.testing.assert_array_equal(copy.timestamps_ns, original.timestamps_ns + shift_ns)  # one clock: the IMU's
    np.testing.assert_array_equal(copy.imu_timestamps_ns, original.imu_timestamps_ns)
    np.testing.assert_allclose(copy.imu, original.imu, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(copy.has_groundtruth, original.has_groundtruth)
    np.testing.assert_allclose(copy.poses, original.poses, atol=1e-9)  # body poses back in the camera frame
    np.testing.assert_allclose(copy.calibration.T_cam_imu, original.calibration.T_cam_imu, atol=1e-12)
    assert copy.calibration.timeshift_cam_imu == 0.0 and copy.imu_per_frame == original.imu_per_frame == 10
    for a, b in zip(original.images.paths()[:3], copy.images.paths()[:3]):
        np.testing.assert_array_equal(decode_frame(a, None), decode_frame(b, None))


def test_a_folder_of_recordings_is_numbered_in_name_order_and_errors_name_the_file(exported, tmp_path):
    for name in ("MH_02", "MH_01"):
        shutil.copytree(exported / "mav0", tmp_path / name / "mav0")
    source = EurocSource(tmp_path)
    assert source.available() == [1, 2] and [source.sequence_name(n) for n in (1, 2)] == ["MH_01", "MH_02"]
    with pytest.raises(DataFormatError, match="no EuRoC recording 3"):
        source.read(3)
    gt = tmp_path / "MH_02" / "mav0" / "state_groundtruth_estimate0" / "data.csv"
    lines = gt.read_text().splitlines()
    gt.write_text("\n".join(lines[:3] + [lines[3].replace(",", ",oops,", 1)] + lines[4:]) + "\n")
    with pytest.raises(DataFormatError, match=r"state_groundtruth_estimate0/data.csv:4: ground-truth value 'oops' is not a number"):
        source.read(2)
    gt.unlink()
    with pytest.raises(DataFormatError, match=r"state_groundtruth_estimate0/data.csv: file not found"):
        source.read(2)


def test_extra_ground_truth_columns_are_read_past(exported, tmp_path):
    """The real EuRoC ground truth has 17 columns (velocity and biases after the pose)."""
    shutil.copytree(exported / "mav0", tmp_path / "mav0")
    gt = tmp_path / "mav0" / "state_groundtruth_estimate0" / "data.csv"
    lines = gt.read_text().splitlines()
    gt.write_text("\n".join([lines[0] + ",v_x,v_y,v_z"] + [line + ",0.1,0.2,0.3" for line in lines[1:]]) + "\n")
    np.testing.assert_allclose(read_synchronized(EurocSource(tmp_path), 1).poses, read_synchronized(EurocSource(exported), 1).poses)


def test_repeated_rows_keep_the_first_and_two_frames_under_one_stamp_are_refused(exported, tmp_path):
    shutil.copytree(exported / "mav0", tmp_path / "mav0")
    for sensor in ("cam0", "imu0", "state_groundtruth_estimate0"):
        path = tmp_path / "mav0" / sensor / "data.csv"
        lines = path.read_text().splitlines()
        path.write_text("\n".join(lines[:5] + [lines[4]] + lines[5:]) + "\n")  # line 5 twice
    copy, original = read_synchronized(EurocSource(tmp_path), 1), read_synchronized(EurocSource(exported), 1)
    np.testing.assert_array_equal(copy.timestamps_ns, original.timestamps_ns)
    np.testing.assert_array_equal(copy.imu, original.imu)
    np.testing.assert_array_equal(copy.poses, original.poses)
    cam = tmp_path / "mav0" / "cam0" / "data.csv"
    lines = cam.read_text().splitlines()
    lines[5] = lines[3].split(",")[0] + "," + lines[5].split(",")[1]  # line 6's frame under line 4's stamp
    cam.write_text("\n".join(lines[:4] + lines[5:]) + "\n")
    with pytest.raises(DataFormatError, match=r"cam0/data.csv:5: frame \S+ has the timestamp \d+ of frame \S+ \(line 4\)"):
        EurocSource(tmp_path).read(1)


def test_the_grid_follows_the_two_rates():
    images, imu, truth, calibration = hand_made_inputs()
    half_rate = replace(imu, timestamps_ns=imu.timestamps_ns[::2], gyro=imu.gyro[::2], accel=imu.accel[::2])  # 100 Hz
    sequence = synchronize("h99", images, half_rate, truth, calibration)
    assert sequence.imu_per_frame == 5 and sequence.imu_windows().shape == (sequence.num_frames - 1, 6, 6)
    np.testing.assert_array_equal(sequence.imu_timestamps_ns[::5], sequence.timestamps_ns)


def test_data_euroc_trains_and_evaluates_on_the_export(exported, tmp_path):
    run = tmp_path / "run"
    run_cli("duvio-train", "experiment=quickstart", "data=euroc", f"data.root={exported}", f"data.cache_dir={tmp_path / 'cache'}",
            "data.train_sequences=[1]", "data.val_sequences=[1]", "data.test_sequences=[1]", "data.image_size=[64,32]",
            "data.cache_size=[64,32]", "data.seq_len=5", "data.num_workers=0", "data.batch_size=4", "trainer.max_epochs=1",
            "trainer.enable_progress_bar=false", "test_scenarios=[original]", f"hydra.run.dir={run}", cwd=tmp_path)
    metrics = load_metrics(run / "metrics.json")[1]
    model = metrics["h01"]["original"]["model"]
    assert np.isfinite(model["ate_rmse_m"]) and model["ate_rmse_m"] >= 0 and np.isfinite(model["trans_rmse_m"]).all()
    assert (run / "trajectories" / "h01_original_est.tum").is_file()
