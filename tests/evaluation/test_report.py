"""duvio-report on a real (tiny) multirun of duvio-train with test_scenarios, a failed job included."""

import json
import statistics

import pytest

from duvio.errors import DataFormatError
from duvio.evaluation.metrics_file import load_metrics
from duvio.evaluation.sweep import expected_jobs, read_sweep
from tests.conftest import hparams_tab, run_cli, tiny_overrides


@pytest.fixture(scope="module")
def sweep(tiny_dataset, tmp_path_factory):
    """lr 3e-4 with seeds 0 and 1, then lr -1: job 2 fails its config check, so the sweep stops and job 3 never starts."""
    root, _ = tiny_dataset
    folder = tmp_path_factory.mktemp("sweep")
    result = run_cli("duvio-train", "-m", "experiment=quickstart", "trainer.max_epochs=1", *tiny_overrides(root, folder / "cache"),
                     "test_scenarios=[original,turbid]", "optim.lr=3e-4,-1", "seed=0,1", f"hydra.sweep.dir={folder / 'sweep'}",
                     cwd=folder, ok=False)
    assert result.returncode != 0 and "optim.lr" in result.stderr
    return folder / "sweep"


def test_training_with_test_scenarios_leaves_the_evaluation_in_the_run_dir(sweep):
    metrics = load_metrics(sweep / "0" / "metrics.json")[1]
    assert set(metrics["h07"]) == {"original", "turbid"} and "mean_motion" in metrics["h07"]["turbid"]
    assert list((sweep / "0" / "trajectories").glob("*.tum"))


def test_the_report_groups_seeds_and_names_the_failed_and_missing_jobs(sweep, capsys):
    from duvio.cli import report

    assert expected_jobs(sweep) == 4
    assert report.main([str(sweep)]) == 0
    text = (sweep / "report.md").read_text()
    assert "2 of 4 runs have metrics" in text
    assert "- run 2 (`optim.lr=-1`, seed 0): no metrics.json" in text and "- run 3: no folder" in text
    runs = [load_metrics(sweep / str(n) / "metrics.json")[1]["h07"]["turbid"]["model"] for n in (0, 1)]
    ate = [r["ate_rmse_m"] for r in runs]
    row = next(line for line in text.splitlines() if line.startswith("| optim.lr=0.0003 | h07 | turbid | 2 |"))
    assert f"{statistics.mean(ate):.4g} ± {statistics.stdev(ate):.2g}" in row
    trans = [statistics.mean(r["trans_rmse_m"]) for r in runs]
    assert f"{statistics.mean(trans):.4g} ± {statistics.stdev(trans):.2g}" in row
    for metric in ("ate_rmse_m", "trans_rmse_m", "rot_rmse_deg"):
        assert (sweep / f"report_{metric}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_report_takes_a_baseline_method_and_refuses_a_folder_without_runs(sweep, tmp_path):
    from duvio.cli import report

    assert report.main([str(sweep), "--method", "zero_motion"]) == 0
    zero = load_metrics(sweep / "0" / "metrics.json")[1]["h07"]["original"]["zero_motion"]["ate_rmse_m"]
    assert f"| optim.lr=0.0003 | h07 | original | 2 | {zero:.4g} ± 0 |" in (sweep / "report.md").read_text()
    runs, missing = read_sweep(sweep)
    assert [r.number for r in runs] == [0, 1, 2] and missing == [3]
    with pytest.raises(SystemExit, match="no runs"):
        report.main([str(tmp_path)])


def test_each_run_shows_its_settings_and_final_metrics_in_the_hparams_tab(sweep):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    settings, columns = hparams_tab(sweep / "1" / "tensorboard")
    assert settings["seed"] == 1 and settings["model"] == "U-VIO" and settings["scenario"] == "original"
    assert settings["dehazer"] == "none" and settings["lr"] == pytest.approx(3e-4) and settings["image_size"] == "64x32"
    assert {"val/loss", "test/h07/turbid/model/ate_rmse_m", "test/h07/original/model/trans_rmse_m_mean"} <= columns
    events = EventAccumulator(str(sweep / "1" / "tensorboard"))
    events.Reload()
    assert "hp_metric" not in events.Tags()["scalars"]  # Lightning's placeholder is off
    model = load_metrics(sweep / "1" / "metrics.json")[1]["h07"]["turbid"]["model"]
    assert events.Scalars("test/h07/turbid/model/ate_rmse_m")[-1].value == pytest.approx(model["ate_rmse_m"], rel=1e-6)
    assert events.Scalars("test/h07/turbid/model/trans_rmse_m_mean")[-1].value == pytest.approx(
        statistics.mean(model["trans_rmse_m"]), rel=1e-6)
    assert events.Scalars("test/h07/turbid/model/ate_rmse_m")[-1].step > 0  # at the checkpoint's training step


def test_a_folder_of_named_runs_is_reported_with_its_dehazer_evaluation(sweep, tmp_path):
    import shutil

    from duvio.cli import report

    shutil.copytree(sweep / "0", tmp_path / "uvio_eval")
    shutil.copytree(sweep / "0" / ".hydra", tmp_path / "uvio" / ".hydra")  # a training run without metrics: not a row
    dehazer = {scenario: {method: {"psnr": psnr, "ssim": 0.5, "mse": 1.0, "rmse": 1.0, "latency_ms": 1.0}
                          for method, psnr in (("model", 30.0 + k), ("identity", float("inf") if scenario == "original" else 20.0 + k))}
               for k, scenario in enumerate(("original", "turbid"))}
    (tmp_path / "dehazer_eval" / ".hydra").mkdir(parents=True)
    (tmp_path / "dehazer_eval" / ".hydra" / "overrides.yaml").write_text("- ckpt_path=d.pt\n")
    (tmp_path / "dehazer_eval" / "metrics.json").write_text(json.dumps(dehazer))
    assert report.main([str(tmp_path)]) == 0
    text = (tmp_path / "report.md").read_text()
    assert "2 of 2 runs have metrics." in text and "| uvio |" not in text
    ate = load_metrics(sweep / "0" / "metrics.json")[1]["h07"]["turbid"]["model"]["ate_rmse_m"]
    assert f"| uvio_eval | h07 | turbid | 1 | {ate:.4g} ± 0 |" in text
    assert "| dehazer_eval | test frames | turbid | 1 | 31 ± 0 | 0.5 ± 0 |" in text
    assert "| identity | test frames | original | 1 | inf ± 0 |" in text and "| identity | test frames | turbid | 1 | 21 ± 0 |" in text
    assert (tmp_path / "report_psnr.png").read_bytes()[:4] == b"\x89PNG"


def test_metrics_files_record_their_kind_and_schema_and_old_ones_still_read(tmp_path):
    from duvio.evaluation.metrics_file import SCHEMA, write_metrics

    pose = {"h01": {"original": {"model": {"ate_rmse_m": 0.1}}}}
    write_metrics(tmp_path / "pose.json", "pose", pose)
    assert json.loads((tmp_path / "pose.json").read_text()) == {"kind": "pose", "schema": SCHEMA, "results": pose}
    assert load_metrics(tmp_path / "pose.json") == ("pose", pose)
    dehazer = {"turbid": {"model": {"psnr": 30.0}, "identity": {"psnr": 20.0}}}
    (tmp_path / "old_dehazer.json").write_text(json.dumps(dehazer))  # schema 1: no header
    (tmp_path / "old_pose.json").write_text(json.dumps(pose))
    assert load_metrics(tmp_path / "old_dehazer.json") == ("dehazer", dehazer)
    assert load_metrics(tmp_path / "old_pose.json") == ("pose", pose)
    (tmp_path / "future.json").write_text(json.dumps({"kind": "pose", "schema": SCHEMA + 1, "results": pose}))
    with pytest.raises(DataFormatError, match=rf"future.json: metrics.json of schema {SCHEMA + 1}"):
        load_metrics(tmp_path / "future.json")
    with pytest.raises(ValueError, match="unknown metrics kind"):
        write_metrics(tmp_path / "x.json", "trajectory", pose)
