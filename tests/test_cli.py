"""The console commands, run as a user runs them."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.errors import ConfigCompositionException
from omegaconf.errors import MissingMandatoryValue

from duvio.cli import data as data_cli
from duvio.config import CONF_DIR

BIN = Path(sys.executable).parent
INFO_KEYS = {"sequence", "frames", "duration_s", "imu_rows", "imu_rate_hz", "gt_poses", "interpolated_poses", "dropped_frames", "path_length_m"}


def _run(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / args[0]), *args[1:]], cwd=cwd, capture_output=True, text=True, timeout=300)


def test_synth_then_info(tmp_path):
    out = tmp_path / "data"
    result = _run("duvio-synth", f"out_dir={out}", "sequences=[1,7]", "num_frames=20", "seed=0", "seabed_texels=256",
                  f"hydra.run.dir={tmp_path / 'run'}", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert "h07" in result.stdout and "ready in" in result.stdout
    assert (out / "Harbor_sites_sequences" / "harbor_sequence_07_raw_data" / "raw_data" / "harbor_images_sequence_07" / "frame000019.png").is_file()
    for root in (out, out / "Harbor_sites_sequences"):
        info = _run("duvio-data", "info", str(root), "--json", cwd=tmp_path)
        assert info.returncode == 0, info.stderr
        rows = json.loads(info.stdout)
        assert [r["sequence"] for r in rows] == ["h01", "h07"]
        assert all(set(r) == INFO_KEYS for r in rows)
        assert rows[0]["frames"] == 20 and rows[0]["imu_rate_hz"] == pytest.approx(200.0, rel=1e-3)


def test_synth_rejects_an_unknown_key(tmp_path):
    result = _run("duvio-synth", "seqences=[1]", f"hydra.run.dir={tmp_path}", cwd=tmp_path)
    assert result.returncode != 0
    assert "seqences" in result.stderr


def test_synth_rejects_a_bad_trajectory_before_rendering(tmp_path):
    (tmp_path / "bad.tum").write_text("0 0 0 2 0 0 0 1\n0.1 0 0 oops 0 0 0 1\n")
    result = _run("duvio-synth", f"out_dir={tmp_path / 'out'}", "trajectory=bad.tum", f"hydra.run.dir={tmp_path / 'run'}", cwd=tmp_path)
    assert result.returncode != 0
    assert "bad.tum:2: not a number" in result.stderr
    assert not (tmp_path / "out").exists()


def test_info_reports_a_missing_folder(tmp_path, capsys):
    assert data_cli.main(["info", str(tmp_path / "missing")]) == 1
    assert "does not exist" in capsys.readouterr().err


def test_info_table(tiny_dataset, capsys):
    assert data_cli.main(["info", str(tiny_dataset[0])]) == 0
    table = capsys.readouterr().out
    assert "interpolated" in table and "h01" in table and "h07" in table


@pytest.mark.parametrize("name", ["synthetic", "aqualoc"])
def test_data_configs_compose_with_the_schema(name):
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        data = compose(config_name=f"data/{name}").data
    assert list(data.train_sequences) == [2, 4, 6] and list(data.val_sequences) == [3, 5]
    assert list(data.test_sequences) == [1, 7]
    if name == "aqualoc":
        with pytest.raises(MissingMandatoryValue):
            _ = data.root  # the real download's path must be given
        assert data.fraction == pytest.approx(1 / 3) and not data.synthesize_if_missing
    else:
        assert data.root.endswith("synthetic") and data.fraction == 1.0
    with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
        with pytest.raises(ConfigCompositionException, match="trian_sequences"):
            compose(config_name=f"data/{name}", overrides=["data.trian_sequences=[1]"])


def test_bench_data_reports_cold_and_warm_loads(tiny_dataset, capsys):
    from duvio.cli import bench

    assert bench.main(["data", str(tiny_dataset[0]), "--sequence", "7", "--size", "64", "32"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["sequence"] == "h07" and report["frames"] == 36 and report["resolution"] == "64x32"
    assert report["cache_mib"] == pytest.approx(36 * 64 * 32 / 2**20, abs=0.05)
