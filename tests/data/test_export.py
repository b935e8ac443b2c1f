"""Degraded copies in the AQUALOC layout and the scenario preview."""

import hashlib

import numpy as np
import pytest
import yaml

from duvio.cli import data as data_cli
from duvio.data import aqualoc
from duvio.data.aqualoc import HARBOR
from duvio.data.cache import decode_frame
from duvio.data.export import export_degraded
from duvio.data.rosbag import import_bag
from duvio.data.sync import load_sequence
from duvio.errors import DataFormatError
from tests.conftest import run_cli


def _frames_digest(root) -> str:
    sequence = load_sequence(root, 7)
    return hashlib.sha1(b"".join(p.read_bytes() for p in sequence.images.paths())).hexdigest()


def test_degraded_copy_reads_back_with_the_same_timing_and_poses(tiny_dataset, tmp_path):
    root, _ = tiny_dataset
    target = export_degraded(root, 7, tmp_path / "a", "turbid", seed=1, window=11, progress=False)
    original, copy = load_sequence(root, 7), load_sequence(target, 7)
    np.testing.assert_array_equal(copy.timestamps_ns, original.timestamps_ns)
    np.testing.assert_allclose(copy.poses, original.poses)
    np.testing.assert_allclose(copy.imu, original.imu)
    clean = decode_frame(original.images.paths()[3], None).astype(float)
    degraded = decode_frame(copy.images.paths()[3], None).astype(float)
    assert clean.shape == degraded.shape and np.abs(clean - degraded).mean() > 3
    again = export_degraded(root, 7, tmp_path / "b", "turbid", seed=1, window=11, progress=False)
    assert _frames_digest(again) == _frames_digest(target)


def test_preview_writes_a_png_with_the_turbid_terms_one_by_one(tiny_dataset, tmp_path, capsys):
    out = tmp_path / "preview.png"
    assert data_cli.main(["preview", "--root", str(tiny_dataset[0]), "--sequence", "1", "--size", "128", "64", "--out", str(out)]) == 0
    image = decode_frame(out, None)
    assert image.shape == (24 + 3 * 64, 6 * 128)  # clean, distortion, then turbid's medium and its three terms
    assert "turbid: medium | + forward scatter | + marine snow | + low light" in capsys.readouterr().out
    columns = [image[24:, k * 128 : (k + 1) * 128].astype(float) for k in range(6)]
    changes = [float(abs(a - b).max()) for a, b in zip(columns[2:], columns[3:])]
    assert min(changes) >= 3, f"each term changes some pixels by 3 grey levels or more: {changes}"
    assert data_cli.main(["preview", "--root", str(tiny_dataset[0]), "--sequence", "1", "--size", "128", "64", "--out", str(out),
                          "--no-terms"]) == 0
    assert decode_frame(out, None).shape == (24 + 3 * 64, 3 * 128)


def test_degrade_command_writes_a_copy_and_refuses_the_source(tiny_dataset, tmp_path):
    root, _ = tiny_dataset
    result = run_cli("duvio-data", "degrade", "--root", str(root), "--out", str(tmp_path / "copy"), "--sequence", "7", "--scenario", "turbid",
                     "--severity", "0.8", "--seed", "3", cwd=tmp_path)
    copy = load_sequence(tmp_path / "copy", 7)
    np.testing.assert_allclose(copy.poses, load_sequence(root, 7).poses)
    assert str(tmp_path / "copy") in result.stdout + result.stderr
    clean = decode_frame(load_sequence(root, 7).images.paths()[0], None).astype(float)
    assert np.abs(decode_frame(copy.images.paths()[0], None) - clean).mean() > 3
    before = sorted(p.relative_to(root) for p in root.rglob("*"))
    for source, out in ((root, root), (root.parent, root.parent), (root, root / "copies")):  # itself, or inside it
        with pytest.raises(SystemExit, match="must not overwrite the source dataset, nor lie inside it"):
            data_cli.main(["degrade", "--root", str(source), "--out", str(out), "--sequence", "7", "--scenario", "turbid"])
    assert sorted(p.relative_to(root) for p in root.rglob("*")) == before, "nothing was written into the dataset"
    with pytest.raises(SystemExit, match="unknown scenario 'murky'"):
        data_cli.main(["degrade", "--root", str(root), "--out", str(tmp_path / "x"), "--sequence", "7", "--scenario", "murky"])
    assert not (tmp_path / "x").exists()


def test_euroc_and_bag_exports_read_back_to_the_same_frames_and_imu(tiny_dataset, tmp_path):
    root, _ = tiny_dataset
    original = load_sequence(root, 7)
    files = aqualoc.locate_sequence(root, 7)
    images = aqualoc.read_image_csv(files.image_csv, files.image_dir)
    imu = aqualoc.read_imu_csv(files.imu_csv)
    shift_ns = round(original.calibration.timeshift_cam_imu * 1e9)
    copy = load_sequence(export_degraded(root, 7, tmp_path / "aqualoc", "turbid", seed=2, progress=False), 7)
    degraded = [decode_frame(p, None) for p in copy.images.paths()]

    mav0 = export_degraded(root, 7, tmp_path / "euroc", "turbid", seed=2, progress=False, fmt="euroc") / "mav0"
    rows = [line.split(",") for line in (mav0 / "cam0" / "data.csv").read_text().splitlines()[1:]]
    assert [int(t) for t, _ in rows] == list(images.timestamps_ns + shift_ns)  # on the IMU clock
    for (_, name), frame in zip(rows, degraded):
        np.testing.assert_array_equal(decode_frame(mav0 / "cam0" / "data" / name, None), frame)
    table = np.loadtxt(mav0 / "imu0" / "data.csv", delimiter=",", comments="#", dtype=np.float64)
    assert np.array_equal(np.loadtxt(mav0 / "imu0" / "data.csv", delimiter=",", comments="#", usecols=0, dtype=np.int64), imu.timestamps_ns)
    np.testing.assert_array_equal(table[:, 1:], np.hstack([imu.gyro, imu.accel]))
    camera = yaml.safe_load((mav0 / "cam0" / "sensor.yaml").read_text())
    T_BS = np.array(camera["T_BS"]["data"]).reshape(4, 4)
    np.testing.assert_allclose(T_BS @ original.calibration.T_cam_imu, np.eye(4), atol=1e-12)
    assert camera["intrinsics"] == list(original.calibration.intrinsics) and camera["rate_hz"] == pytest.approx(20.0, rel=1e-3)
    truth = np.loadtxt(mav0 / "state_groundtruth_estimate0" / "data.csv", delimiter=",", comments="#")
    body = original.poses[original.has_groundtruth] @ original.calibration.T_cam_imu
    np.testing.assert_allclose(truth[:, 1:4], body[:, :3, 3], atol=1e-9)

    # the bag through duvio-data's own commands (their flags reach the library in order)
    data_cli.main(["degrade", "--root", str(root), "--out", str(tmp_path / "bag"), "--sequence", "7", "--scenario", "turbid",
                   "--seed", "2", "--format", "rosbag"])
    bag = tmp_path / "bag" / "h07_turbid.bag"
    data_cli.main(["import-bag", "--bag", str(bag), "--out", str(tmp_path / "imported"), "--sequence", "7",
                   "--image-topic", "/cam0/image_raw", "--imu-topic", "/imu0"])
    raw = tmp_path / "imported" / HARBOR.folder / HARBOR.raw_archive_folder(7) / "raw_data"
    back = aqualoc.read_image_csv(raw / HARBOR.image_csv(7), raw / HARBOR.images_folder(7))
    np.testing.assert_array_equal(back.timestamps_ns, images.timestamps_ns + shift_ns)
    for path, frame in zip(back.paths(), degraded):
        np.testing.assert_array_equal(decode_frame(path, None), frame)
    again = aqualoc.read_imu_csv(raw / HARBOR.imu_csv(7))
    np.testing.assert_array_equal(again.timestamps_ns, imu.timestamps_ns)
    np.testing.assert_array_equal(np.hstack([again.gyro, again.accel]), np.hstack([imu.gyro, imu.accel]))
    with pytest.raises(DataFormatError, match=r"no sensor_msgs/msg/Image topic '/cam1'"):
        import_bag(bag, tmp_path / "other", 7, image_topic="/cam1")
    with pytest.raises(SystemExit, match=r"no sensor_msgs/msg/Imu topic '/imu1'"):
        data_cli.main(["import-bag", "--bag", str(bag), "--out", str(tmp_path / "other"), "--sequence", "7", "--imu-topic", "/imu1"])
