"""Degraded copies in the AQUALOC layout and the scenario preview."""

import hashlib

import numpy as np
import pytest

from duvio.cli import data as data_cli
from duvio.data.cache import decode_frame
from duvio.data.export import export_degraded
from duvio.data.sync import load_sequence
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


def test_preview_writes_a_png(tiny_dataset, tmp_path):
    out = tmp_path / "preview.png"
    assert data_cli.main(["preview", str(tiny_dataset[0]), "--sequence", "1", "--size", "128", "64", "--out", str(out)]) == 0
    image = decode_frame(out, None)
    assert image.shape == (24 + 3 * 64, 3 * 128)


def test_degrade_command_writes_a_copy_and_refuses_the_source(tiny_dataset, tmp_path):
    root, _ = tiny_dataset
    result = run_cli("duvio-data", "degrade", str(root), str(tmp_path / "copy"), "--sequence", "7", "--scenario", "turbid",
                     "--severity", "0.8", "--seed", "3", cwd=tmp_path)
    copy = load_sequence(tmp_path / "copy", 7)
    np.testing.assert_allclose(copy.poses, load_sequence(root, 7).poses)
    assert str(tmp_path / "copy") in result.stdout + result.stderr
    clean = decode_frame(load_sequence(root, 7).images.paths()[0], None).astype(float)
    assert np.abs(decode_frame(copy.images.paths()[0], None) - clean).mean() > 3
    before = sorted(p.relative_to(root) for p in root.rglob("*"))
    for source, out in ((root, root), (root.parent, root.parent), (root, root / "copies")):  # itself, or inside it
        with pytest.raises(SystemExit, match="must not overwrite the source dataset, nor lie inside it"):
            data_cli.main(["degrade", str(source), str(out), "--sequence", "7", "--scenario", "turbid"])
    assert sorted(p.relative_to(root) for p in root.rglob("*")) == before, "nothing was written into the dataset"
    with pytest.raises(SystemExit, match="unknown scenario 'murky'"):
        data_cli.main(["degrade", str(root), str(tmp_path / "x"), "--sequence", "7", "--scenario", "murky"])
    assert not (tmp_path / "x").exists()
