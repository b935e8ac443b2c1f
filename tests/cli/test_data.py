"""The console commands, run as a user runs them."""

import json

import pytest

from duvio.cli import data as data_cli
from tests.conftest import run_cli

INFO_KEYS = {"sequence", "frames", "duration_s", "imu_rows", "imu_rate_hz", "gt_poses", "interpolated_poses", "dropped_frames", "path_length_m"}




def test_synth_then_info(tmp_path):
    out = tmp_path / "data"
    result = run_cli("duvio-synth", f"out_dir={out}", "sequences=[1,7]", "num_frames=20", "seed=0", "seabed_texels=256",
                  f"hydra.run.dir={tmp_path / 'run'}", cwd=tmp_path)
    assert "h07" in result.stdout and "ready in" in result.stdout
    assert (out / "Harbor_sites_sequences" / "harbor_sequence_07_raw_data" / "raw_data" / "harbor_images_sequence_07" / "frame000019.png").is_file()
    for root in (out, out / "Harbor_sites_sequences"):
        info = run_cli("duvio-data", "info", "--root", str(root), "--json", cwd=tmp_path)
        assert info.returncode == 0, info.stderr
        rows = json.loads(info.stdout)
        assert [r["sequence"] for r in rows] == ["h01", "h07"]
        assert all(set(r) == INFO_KEYS for r in rows)
        assert rows[0]["frames"] == 20 and rows[0]["imu_rate_hz"] == pytest.approx(200.0, rel=1e-3)


def test_synth_rejects_an_unknown_key(tmp_path):
    result = run_cli("duvio-synth", "seqences=[1]", f"hydra.run.dir={tmp_path}", cwd=tmp_path, ok=False)
    assert result.returncode != 0
    assert "seqences" in result.stderr


def test_synth_rejects_a_bad_trajectory_before_rendering(tmp_path):
    (tmp_path / "bad.tum").write_text("0 0 0 2 0 0 0 1\n0.1 0 0 oops 0 0 0 1\n")
    result = run_cli("duvio-synth", f"out_dir={tmp_path / 'out'}", "trajectory=bad.tum", f"hydra.run.dir={tmp_path / 'run'}", cwd=tmp_path, ok=False)
    assert result.returncode != 0
    assert "bad.tum:2: not a number" in result.stderr
    assert not (tmp_path / "out").exists()


def test_info_reports_a_missing_folder(tmp_path, capsys):
    with pytest.raises(SystemExit) as stop:
        data_cli.main(["info", "--root", str(tmp_path / "missing")])
    assert str(stop.value.code).startswith("duvio-data: error: ") and "does not exist" in str(stop.value.code)


def test_info_table(tiny_dataset, capsys):
    assert data_cli.main(["info", "--root", str(tiny_dataset[0])]) == 0
    table = capsys.readouterr().out
    assert "interpolated" in table and "h01" in table and "h07" in table


def test_a_bug_keeps_its_traceback_while_bad_input_is_one_line():
    from duvio.cli import user_errors

    with pytest.raises(SystemExit, match="prog: error: bad value"):
        with user_errors("prog"):
            raise ValueError("bad value")
    for bug in (KeyError("key"), RuntimeError("out of memory")):
        with pytest.raises(type(bug)):
            with user_errors("prog"):
                raise bug
