"""duvio-train and duvio-eval end to end on the tiny dataset (as a user runs them)."""

import json
import os
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch
from omegaconf import OmegaConf
from scipy.spatial.transform import Rotation

from duvio import geometry
from duvio.cli.score import main as score_main
from duvio.config import DataConfig, EvalConfig, ScenarioConfig
from duvio.data import aqualoc
from duvio.data.datamodule import PoseDataModule
from duvio.data.sync import load_sequence
from duvio.data.trajectory_files import read_tum, write_tum
from duvio.evaluation.baselines import mean_motion
from duvio.evaluation.metrics import ate_rmse, rpe
from duvio.evaluation.metrics_file import load_metrics
from duvio.evaluation.trajectories import evaluate
from duvio.hardware import auto_precision
from duvio.tasks.pose import PoseTask
from tests.conftest import BIN, run_cli, tiny_overrides

METRIC_KEYS = {
    "trans_rmse_m", "rot_rmse_deg", "ate_rmse_m", "rpe_trans_m", "rpe_rot_deg", "gt_rpe_trans_m", "gt_rpe_rot_deg", "drift_pct"
}
METHODS = {"model", "zero_motion", "mean_motion", "imu_only", "vision_only", "inertial_only"}




@pytest.fixture(scope="module")
def trained(tiny_dataset, tmp_path_factory) -> Path:
    """A quickstart run, one epoch on the tiny dataset."""
    root, _ = tiny_dataset
    run = tmp_path_factory.mktemp("train")
    run_cli("duvio-train", "experiment=quickstart", "trainer.max_epochs=1", *tiny_overrides(root, run / "cache"),
         f"hydra.run.dir={run}", cwd=run)
    return run


def test_train_leaves_checkpoints_logs_and_the_resolved_config(trained):
    assert (trained / "checkpoints" / "last.ckpt").is_file()
    assert list((trained / "tensorboard").glob("events.out.tfevents.*"))
    config = OmegaConf.load(trained / "config.yaml")
    assert config.data.image_size == [64, 32] and "image_size" not in config.model and config.optim.schedule == "cosine"


def test_the_checkpoint_records_the_training_splits_mean_translation(trained):
    """What ``mean_motion`` predicts: the mean of h01's (training) pair translations, not h07's (validation)."""
    config = OmegaConf.load(trained / "config.yaml")
    module = PoseDataModule(config.data, ScenarioConfig(), progress=False)
    module.setup("fit")
    means = {split: np.concatenate(module.datasets[split].targets)[:, geometry.TRANSLATION].mean(axis=0) for split in ("train", "val")}
    recorded = torch.load(trained / "checkpoints" / "last.ckpt", weights_only=True)["state_dict"]["train_mean_translation"]
    np.testing.assert_allclose(recorded.numpy(), means["train"], rtol=1e-5)
    assert np.abs(means["train"] - means["val"]).max() > 1e-3 and np.abs(means["train"]).max() > 1e-3


def test_training_resumes_from_last_checkpoint(trained, tiny_dataset, tmp_path):
    run = Path(shutil.copytree(trained, tmp_path / "run"))  # the shared run stays as it is
    before = torch.load(run / "checkpoints" / "last.ckpt", weights_only=True)
    result = run_cli("duvio-train", "experiment=quickstart", "trainer.max_epochs=2",
                  *tiny_overrides(tiny_dataset[0], trained / "cache"), f"hydra.run.dir={run}", cwd=run)
    assert "resuming from" in result.stdout
    after = torch.load(run / "checkpoints" / "last.ckpt", weights_only=True)
    assert (before["epoch"], after["epoch"]) == (0, 1)
    assert after["global_step"] == 2 * before["global_step"] > 0
    steps = [int(checkpoint["optimizer_states"][0]["state"][0]["step"]) for checkpoint in (before, after)]
    assert steps == [before["global_step"], after["global_step"]], "Adam's moments carried on, not restarted"
    assert any(not torch.equal(after["state_dict"][k], v) for k, v in before["state_dict"].items())
    assert torch.load(trained / "checkpoints" / "last.ckpt", weights_only=True)["global_step"] == before["global_step"]


@pytest.fixture(scope="module")
def evaluated(trained, tiny_dataset, tmp_path_factory) -> tuple[Path, str]:
    """duvio-eval of the trained run on h01 and h07 under two scenarios: its folder and its output."""
    work = tmp_path_factory.mktemp("eval")
    result = run_cli("duvio-eval", f"ckpt_path={trained / 'checkpoints' / 'last.ckpt'}", f"data.root={tiny_dataset[0]}",
                  f"data.cache_dir={work / 'cache'}", "data.test_sequences=[1,7]", "scenarios=[original,turbid]",
                  "progress=false", f"hydra.run.dir={work / 'eval'}", cwd=work)
    return work / "eval", result.stdout


def test_eval_writes_metrics_and_trajectories(evaluated):
    out, stdout = evaluated
    assert "zero_motion" in stdout
    metrics = load_metrics(out / "metrics.json")[1]
    assert set(metrics) == {"h01", "h07"} and set(metrics["h01"]) == {"original", "turbid"}
    for by_method in metrics["h07"].values():
        assert set(by_method) == METHODS
        for values in by_method.values():
            assert set(values) == METRIC_KEYS and len(values["trans_rmse_m"]) == 3 and len(values["rot_rmse_deg"]) == 3
    times, estimate = read_tum(out / "trajectories" / "h01_turbid_est.tum")
    _, reference = read_tum(out / "trajectories" / "h01_turbid_gt.tum")
    np.testing.assert_allclose(estimate[0], reference[0], atol=1e-8)  # starts at the first ground-truth pose
    assert len(times) == len(reference) and (out / "plots" / "h01_turbid.png").is_file()
    for sequence, scenario in (("h01", "turbid"), ("h07", "original")):
        _, reference = read_tum(out / "trajectories" / f"{sequence}_{scenario}_gt.tum")
        for method in METHODS:
            suffix = "est" if method == "model" else method
            _, estimate = read_tum(out / "trajectories" / f"{sequence}_{scenario}_{suffix}.tum")
            written = metrics[sequence][scenario][method]
            assert ate_rmse(estimate, reference) == pytest.approx(written["ate_rmse_m"], rel=1e-5, abs=1e-7), (sequence, method)
            assert rpe(estimate, reference)[0] == pytest.approx(written["rpe_trans_m"], rel=1e-5, abs=1e-7), (sequence, method)
        assert metrics[sequence][scenario]["zero_motion"]["ate_rmse_m"] > 0.01


def _eval_config(data, **options) -> EvalConfig:
    """duvio-eval's options over ``data`` (what :func:`evaluate` reads)."""
    return OmegaConf.merge(OmegaConf.structured(EvalConfig(ckpt_path="unused", **options)), {"data": data})


def test_evaluating_the_same_checkpoint_twice_gives_the_same_numbers(trained, tiny_dataset, tmp_path):
    task = PoseTask.load_from_checkpoint(trained / "checkpoints" / "last.ckpt", map_location="cpu")
    data = OmegaConf.structured(DataConfig(root=str(tiny_dataset[0]), cache_dir=str(tmp_path / "cache"),
                                           test_sequences=[7], image_size=[64, 32], num_workers=0))
    first = evaluate(task, _eval_config(data, scenarios=["distortion"], progress=False), tmp_path / "a")
    second = evaluate(task, _eval_config(data, scenarios=["distortion"], progress=False), tmp_path / "b")
    assert first == second
    assert "survey_prior" not in first["h07"]["distortion"], "no training sequence in the dataset: no survey prior"


def test_the_survey_prior_joins_the_baselines_where_the_dataset_holds_the_training_surveys(trained, tiny_dataset, tmp_path):
    from duvio.data.windows import mean_translation
    from duvio.evaluation.metrics import trajectory_metrics

    task = PoseTask.load_from_checkpoint(trained / "checkpoints" / "last.ckpt", map_location="cpu")
    data = OmegaConf.structured(DataConfig(root=str(tiny_dataset[0]), cache_dir=str(tmp_path / "cache"), train_sequences=[1],
                                           test_sequences=[7], image_size=[64, 32], num_workers=0))
    scores = evaluate(task, _eval_config(data, scenarios=["original"], progress=False), tmp_path / "a")["h07"]["original"]
    h01, h07 = load_sequence(tiny_dataset[0], 1), load_sequence(tiny_dataset[0], 7)
    expected = trajectory_metrics(mean_motion(h07, mean_translation([h01.relative_poses()])), h07.poses, np.flatnonzero(h07.has_groundtruth))
    assert set(scores["survey_prior"]) == set(expected)
    for key, value in expected.items():
        assert scores["survey_prior"][key] == pytest.approx(value, rel=1e-9), key
    _, written = read_tum(tmp_path / "a" / "trajectories" / "h07_original_survey_prior.tum")
    assert ate_rmse(written, h07.poses) == pytest.approx(expected["ate_rmse_m"], rel=1e-5)


def test_eval_dehazer_checkpoint_and_time_symmetric_change_only_the_networks_motions(trained, tiny_dataset, tmp_path):
    from duvio.evaluation.runs import evaluate_checkpoint as run
    from duvio.models.dehazer import IdentityDehazer, build_dehazer, save_dehazer
    from duvio.config import compose_command

    save_dehazer(tmp_path / "identity.pt", {"name": "identity"}, IdentityDehazer())
    spec = {"name": "generator", "backbone": "mobilenet_v2", "decoder_channels": [16, 8, 8, 8, 8], "output": "affine",
            "frames": {"image_size": [64, 32], "cache_size": None}}
    darker = build_dehazer(spec)
    with torch.no_grad():
        darker.head.bias.copy_(torch.tensor([np.log(0.5), 0.0]))  # halves every pixel
    save_dehazer(tmp_path / "darker.pt", spec, darker)

    def evaluate_with(*overrides: str) -> dict:
        cfg = compose_command("eval", [f"ckpt_path={trained / 'checkpoints' / 'last.ckpt'}", f"data.root={tiny_dataset[0]}",
                                      f"data.cache_dir={tmp_path / 'cache'}", "data.test_sequences=[7]", "scenarios=[original]",
                                      "progress=false", *overrides])
        return run(cfg, tmp_path / f"eval{len(list(tmp_path.glob('eval*')))}")["h07"]["original"]

    own = evaluate_with()
    assert evaluate_with(f"dehazer_checkpoint={tmp_path / 'identity.pt'}") == own  # nothing in front changes nothing
    halved = evaluate_with(f"dehazer_checkpoint={tmp_path / 'darker.pt'}")
    assert halved["model"] != own["model"] and halved["zero_motion"] == own["zero_motion"]
    symmetric = evaluate_with("time_symmetric=sequence")  # the network's motions only, baselines as they were
    assert symmetric["model"] != own["model"] and all(symmetric[k] == own[k] for k in ("zero_motion", "mean_motion", "imu_only"))
    with pytest.raises(ValueError, match="time_symmetric"):
        evaluate_with("time_symmetric=true")  # the old switch names its key and the choices
    with pytest.raises(FileNotFoundError, match="missing.pt"):
        evaluate_with(f"dehazer_checkpoint={tmp_path / 'missing.pt'}")


def test_a_reset_state_per_window_differs_from_the_carried_state(trained, tiny_dataset, tmp_path):
    task = PoseTask.load_from_checkpoint(trained / "checkpoints" / "last.ckpt", map_location="cpu")
    data = OmegaConf.structured(DataConfig(root=str(tiny_dataset[0]), cache_dir=str(tmp_path / "cache"),
                                           test_sequences=[7], image_size=[64, 32], num_workers=0, seq_len=5))
    carried = evaluate(task, _eval_config(data, scenarios=["original"], progress=False), tmp_path / "a")["h07"]["original"]
    reset = evaluate(task, _eval_config(data, scenarios=["original"], progress=False, carry_state=False), tmp_path / "b")["h07"]["original"]
    assert reset["model"] != carried["model"]  # later windows start from a zero state
    assert reset["zero_motion"] == carried["zero_motion"] and reset["mean_motion"] == carried["mean_motion"]


class _WindowCounter(torch.nn.Module):
    """Moves every frame pair of a window 0.1 + 0.01 k along x, k the windows its carried state has seen."""

    def forward(self, frames, imu, state, modality, gyro_rotation):
        seen = torch.zeros(()) if state is None else state
        motion = torch.zeros(1, frames.shape[1] - 1, 6)
        motion[..., 0] = 0.1 + 0.01 * seen
        return motion, seen + 1


@pytest.mark.parametrize(("time_symmetric", "carry_state"), [("sequence", True), ("sequence", False), ("window", True)])
def test_time_symmetry_cancels_a_constant_bias_and_keeps_what_the_carried_state_adds(tiny_dataset, tmp_path, time_symmetric, carry_state):
    """Forward, window w moves 0.1 + 0.01 w (carried) or 0.1 (reset). Backwards over the sequence (last
    window first) the inverse of the same, their mean cancels the constant 0.1 and keeps half the state's
    difference; backwards per window (a zero state each) the inverse of 0.1: the mean keeps 0.005 w."""
    from types import SimpleNamespace

    from duvio.evaluation.trajectories import predict

    data = OmegaConf.structured(DataConfig(root=str(tiny_dataset[0]), cache_dir=str(tmp_path / "cache"),
                                           test_sequences=[7], image_size=[64, 32], num_workers=0, seq_len=5))
    module = PoseDataModule.test_split(data, ScenarioConfig(test="original"), False)
    task = SimpleNamespace(net=_WindowCounter(), dehaze=lambda frames: frames)
    pairs = [len(window["target"]) for window in module.datasets["test"]]  # the last window may be shorter
    windows = len(pairs)
    step = np.repeat(np.arange(windows, dtype=float), pairs) if carry_state else np.zeros(sum(pairs))
    forward = predict(task, module, 0, torch.device("cpu"), False, carry_state)
    symmetric = predict(task, module, 0, torch.device("cpu"), False, carry_state, time_symmetric=time_symmetric)
    assert windows > 2 and set(forward) == set(symmetric) == {"model", "vision_only", "inertial_only"}
    kept = 0.005 * (2 * step - (windows - 1)) if time_symmetric == "sequence" and carry_state else 0.005 * step
    for run in forward:  # every run carries its own state
        np.testing.assert_allclose(forward[run][:, 0], 0.1 + 0.01 * step, atol=1e-7)
        np.testing.assert_allclose(symmetric[run][:, 0], kept, atol=1e-7)
        assert not forward[run][:, 1:].any() and not symmetric[run][:, 1:].any()


def test_a_duvio_preset_without_a_dehazer_is_refused(tmp_path):
    result = subprocess.run([str(BIN / "duvio-train"), "experiment=paper_duvio", f"hydra.run.dir={tmp_path}"],
                            cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert result.returncode != 0 and "dehazer.checkpoint" in result.stderr
    assert not (tmp_path / "data").exists()  # refused before any data is generated or read


def test_compare_puts_two_evaluations_side_by_side(tmp_path, capsys):
    from duvio.cli.eval import compare_main

    metrics = {"model": {"ate_rmse_m": 1.0, "trans_rmse_m": [0.1, 0.2, 0.3], "rot_rmse_deg": [1.0, 1.0, 1.0]}}
    for name, scale in (("a", 1.0), ("b", 0.5)):
        (tmp_path / name).mkdir()
        scaled = {k: ([x * scale for x in v] if isinstance(v, list) else v * scale) for k, v in metrics["model"].items()}
        (tmp_path / name / "metrics.json").write_text(json.dumps({"h01": {"turbid": {"model": scaled}}}))
    assert compare_main([str(tmp_path / "a" / "metrics.json"), str(tmp_path / "b" / "metrics.json"), "--names", "U-VIO", "DU-VIO"]) == 0
    table = capsys.readouterr().out
    assert "U-VIO ATE (m)" in table and "DU-VIO rot (deg)" in table
    row = next(line for line in table.splitlines() if line.startswith("h01"))
    assert row.split()[2:] == ["1.0000", "0.2000", "1.0000", "0.5000", "0.1000", "0.5000"]


def test_compare_refuses_bad_input_naming_the_file(tmp_path, capsys):
    from duvio.cli.eval import compare_main

    good = tmp_path / "good.json"
    good.write_text(json.dumps({"h01": {"turbid": {"model": {"ate_rmse_m": 1.0, "trans_rmse_m": [0.1], "rot_rmse_deg": [1.0]}}}}))
    cases = {
        "broken.json": ("{not json", "broken.json: not a duvio metrics.json"),
        "partial.json": (json.dumps({"h01": {"turbid": {"model": {"ate_rmse_m": 1.0}}}}), "partial.json: h01.turbid.model.trans_rmse_m is missing"),
        "other.json": (json.dumps({"h07": {"original": {"model": {"ate_rmse_m": 1, "trans_rmse_m": [0], "rot_rmse_deg": [0]}}}}),
                       "no (sequence, scenario) is in every file"),
    }
    for name, (text, message) in cases.items():
        (tmp_path / name).write_text(text)
        with pytest.raises(SystemExit) as exit_info:
            compare_main([str(good), str(tmp_path / name)])
        assert message in str(exit_info.value) and str(exit_info.value).startswith("duvio-compare: error:")
    for argv, message in (([str(good), str(tmp_path / "absent.json")], "not found:"), ([str(good), "--names", "a", "b"], "one name per")):
        with pytest.raises(SystemExit) as exit_info:
            compare_main(argv)
        assert exit_info.value.code == 2 and message in capsys.readouterr().err


def test_format_metrics_puts_each_method_on_a_row_with_its_numbers():
    from duvio.evaluation.report import format_metrics

    values = {"ate_rmse_m": 1.234, "rpe_trans_m": 0.0123, "rpe_rot_deg": 0.456, "gt_rpe_trans_m": 0.0456, "gt_rpe_rot_deg": 1.5,
              "drift_pct": 12.34, "trans_rmse_m": [0.011, 0.022, 0.033], "rot_rmse_deg": [0.1, 0.2, 0.3]}
    table = format_metrics({"h07": {"turbid": {"model": values, "zero_motion": {**values, "ate_rmse_m": 9.0}}}})
    header, rule, model, zero = table.splitlines()
    assert header.split()[:3] == ["sequence", "scenario", "method"] and set(rule) == {"-"}
    assert model.split() == ["h07", "turbid", "model", "1.234", "0.0123", "0.456", "0.0456", "1.500", "12.3",
                             "0.0110", "0.0220", "0.0330", "0.100", "0.200", "0.300"]
    assert zero.split()[2:4] == ["zero_motion", "9.000"]


def test_the_measured_ground_truth_is_written_on_its_own(evaluated, tiny_dataset):
    out, _ = evaluated
    sequence = load_sequence(tiny_dataset[0], 7)
    times, poses = read_tum(out / "trajectories" / "h07_original_gt_measured.tum")
    np.testing.assert_allclose(times, sequence.timestamps_ns[sequence.has_groundtruth] / 1e9, atol=1e-9)
    np.testing.assert_allclose(poses, sequence.poses[sequence.has_groundtruth], atol=1e-8)
    assert len(times) < sequence.num_frames


def test_duvio_score_reproduces_duvio_eval_and_undoes_a_scale_with_sim3(evaluated, tiny_dataset, tmp_path):
    out, _ = evaluated
    written = load_metrics(out / "metrics.json")[1]
    for sequence, scenario in (("h01", "turbid"), ("h07", "original")):
        est = out / "trajectories" / f"{sequence}_{scenario}_est.tum"
        score_main([str(est), "--gt", str(tiny_dataset[0]), "--sequence", sequence[-1], "--out", str(tmp_path / sequence)])
        scored = json.loads((tmp_path / sequence / "metrics.json").read_text())
        expected = written[sequence][scenario]["model"]
        assert set(scored) == {*expected, "rpe_delta", "rpe_delta_unit"} and (scored["rpe_delta"], scored["rpe_delta_unit"]) == (1, "f")
        for key, value in expected.items():
            assert scored[key] == pytest.approx(value, rel=1e-7, abs=1e-12), (sequence, key)
    times, poses = read_tum(out / "trajectories" / "h07_original_est.tum")
    monocular = geometry.make_pose(Rotation.from_euler("z", 40, degrees=True).as_matrix(), [3.0, -1.0, 2.0]) @ poses
    monocular[:, :3, 3] *= 0.3
    write_tum(tmp_path / "mono.tum", times, monocular)
    gt = out / "trajectories" / "h07_original_gt.tum"

    def ate(path: Path, alignment: str) -> float:
        score_main([str(path), "--gt", str(gt), "--align", alignment, "--out", str(tmp_path / "s")])
        return json.loads((tmp_path / "s" / "metrics.json").read_text())["ate_rmse_m"]

    est = out / "trajectories" / "h07_original_est.tum"
    assert ate(tmp_path / "mono.tum", "sim3") == pytest.approx(ate(est, "sim3"), rel=1e-7)  # Sim(3) ATE ignores the scale
    assert ate(est, "sim3") <= ate(est, "se3") < ate(tmp_path / "mono.tum", "se3") / 2


def test_duvio_score_reads_kitti_and_euroc_and_refuses_bad_files(evaluated, tiny_dataset, tmp_path):
    from duvio.cli.score import main

    out, _ = evaluated
    gt = out / "trajectories" / "h07_original_gt.tum"
    times, poses = read_tum(out / "trajectories" / "h07_original_est.tum")
    main([str(out / "trajectories" / "h07_original_est.tum"), "--gt", str(gt), "--out", str(tmp_path / "tum")])
    reference = json.loads((tmp_path / "tum" / "metrics.json").read_text())
    np.savetxt(tmp_path / "poses.txt", poses[:, :3].reshape(len(poses), 12), fmt="%.12f")
    np.savetxt(tmp_path / "times.txt", times, fmt="%.9f")
    quat = geometry.quaternions_from_poses(poses)
    euroc = np.column_stack([np.round(times * 1e9), poses[:, :3, 3], quat[:, [3, 0, 1, 2]], np.zeros((len(times), 9))])
    header = "#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],q_RS_z []," + ",".join(["extra"] * 9)
    np.savetxt(tmp_path / "state.csv", euroc, fmt="%.9f", delimiter=",", header=header[1:], comments="#")
    for name, extra in (("kitti", ["--format", "kitti", "--times", str(tmp_path / "times.txt"), str(tmp_path / "poses.txt")]),
                        ("euroc", [str(tmp_path / "state.csv")])):
        main([*extra, "--gt", str(gt), "--out", str(tmp_path / name)])
        scored = json.loads((tmp_path / name / "metrics.json").read_text())
        assert scored["ate_rmse_m"] == pytest.approx(reference["ate_rmse_m"], rel=1e-6), name
    lines = (out / "trajectories" / "h07_original_est.tum").read_text().splitlines()
    bad = {
        "columns.tum": (lines[:3] + [" ".join(lines[3].split()[:7])], r"columns.tum:4: expected at least 8 columns \(t x y z qx qy qz qw\), found 7"),
        "unsorted.tum": ([lines[1], lines[0]] + lines[2:], r"unsorted.tum:2: timestamp \d+\.\d+ goes back \(line 1 has \d+\.\d+\)"),
    }
    shifted = [" ".join([f"{float(line.split()[0]) + 1000:.9f}", *line.split()[1:]]) for line in lines]
    bad["elsewhere.tum"] = (shifted, r"share 0 poses within 0.01 s")
    for name, (content, message) in bad.items():
        (tmp_path / name).write_text("\n".join(content) + "\n")
        with pytest.raises(SystemExit, match=message):
            main([str(tmp_path / name), "--gt", str(gt)])
    with pytest.raises(SystemExit, match="KITTI poses carry no times"):
        main([str(tmp_path / "poses.txt"), "--format", "kitti", "--gt", str(gt)])
    with pytest.raises(SystemExit, match=rf"{tmp_path}: no sequences found"):
        main([str(tmp_path / "poses.txt"), "--gt", str(tmp_path)])
    with pytest.raises(SystemExit, match=r"holds sequences \[1, 7\]: give the sequence number"):
        main([str(tmp_path / "poses.txt"), "--gt", str(tiny_dataset[0])])


def _evo(command: str) -> str | None:
    """The path of an evo command in this environment or on the PATH (evo is a dev-only tool: GPL-3.0)."""
    return shutil.which(command, path=f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}")


def _evo_stats(command: str, *args: str, cwd: Path) -> dict:
    """The statistics of an evo command, read from the result file it saves (full precision)."""
    zipped = cwd / f"{command}-{len(list(cwd.glob('*.zip')))}.zip"
    subprocess.run([_evo(command), *args, "--save_results", str(zipped), "--no_warnings"], cwd=cwd, check=True,
                   capture_output=True, env={**os.environ, "MPLBACKEND": "Agg", "HOME": str(cwd)})
    with zipfile.ZipFile(zipped) as archive:
        return json.loads(archive.read("stats.json"))


@pytest.mark.skipif(_evo("evo_ape") is None, reason="evo is not installed (GPL-3.0, a dev-only tool: pip install evo)")
def test_evo_computes_the_same_ate_and_rpe_from_our_files(evaluated, tmp_path):
    out, _ = evaluated
    written = load_metrics(out / "metrics.json")[1]
    for sequence, scenario in (("h01", "original"), ("h07", "turbid")):
        gt, est = (str(out / "trajectories" / f"{sequence}_{scenario}_{kind}.tum") for kind in ("gt", "est"))
        ours = written[sequence][scenario]["model"]
        ape = _evo_stats("evo_ape", "tum", gt, est, "-a", cwd=tmp_path)
        rpe_t = _evo_stats("evo_rpe", "tum", gt, est, "--delta", "1", "--delta_unit", "f", "-r", "trans_part", cwd=tmp_path)
        rpe_r = _evo_stats("evo_rpe", "tum", gt, est, "--delta", "1", "--delta_unit", "f", "-r", "angle_deg", cwd=tmp_path)
        assert ape["rmse"] == pytest.approx(ours["ate_rmse_m"], rel=1e-6)
        assert rpe_t["rmse"] == pytest.approx(ours["rpe_trans_m"], rel=1e-6)
        assert rpe_r["rmse"] == pytest.approx(ours["rpe_rot_deg"], rel=1e-6)
    # RPE over a path length: evo's consecutive pairs along the reference
    score_main([est, "--gt", gt, "--delta", "0.3", "--delta-unit", "m", "--out", str(tmp_path / "delta")])
    ours = json.loads((tmp_path / "delta" / "metrics.json").read_text())
    rpe_t = _evo_stats("evo_rpe", "tum", gt, est, "--delta", "0.3", "--delta_unit", "m", "--pairs_from_reference",
                       "-r", "trans_part", cwd=tmp_path)
    assert rpe_t["rmse"] == pytest.approx(ours["rpe_trans_m"], rel=1e-6) and rpe_t["rmse"] != pytest.approx(ours["ate_rmse_m"])


def test_checkpoints_can_be_chosen_by_the_validation_sequences_trajectory_error(tiny_dataset, tmp_path):
    from duvio.training.runs import train_pose as train
    from duvio.config import compose_command

    overrides = ["experiment=quickstart", "trainer.max_epochs=2", *tiny_overrides(tiny_dataset[0], tmp_path / "cache"),
                 "callbacks=trajectory", "monitor=val/ate_m"]
    best = train(compose_command("train", overrides), tmp_path / "run")
    kept = [p.name for p in (tmp_path / "run" / "checkpoints").glob("epoch*.ckpt")]
    assert kept and all("val_ate_m" in name for name in kept)
    checkpoint = torch.load(tmp_path / "run" / "checkpoints" / "last.ckpt", weights_only=True)
    monitored = [c for k, c in checkpoint["callbacks"].items() if "val/ate_m" in k][0]
    assert monitored["best_model_score"] == pytest.approx(best)
    # The logged ATE is duvio-eval's ATE of the validation sequence under the validation scenario.
    task = PoseTask.load_from_checkpoint(monitored["best_model_path"], map_location="cpu")
    data = OmegaConf.structured(DataConfig(root=str(tiny_dataset[0]), cache_dir=str(tmp_path / "cache"), test_sequences=[7],
                                           image_size=[64, 32], cache_size=[64, 32], seq_len=5, num_workers=0))
    bf16 = auto_precision() == "bf16-mixed"  # as the run trained (precision auto: fp32 where the CPU only emulates bf16)
    evaluated = evaluate(task, _eval_config(data, scenarios=["original"], bf16=bf16, progress=False), tmp_path / "eval")
    assert evaluated["h07"]["original"]["model"]["ate_rmse_m"] == pytest.approx(best, rel=1e-6)
    with pytest.raises(ValueError, match=r"monitor='val/ate_m' is out of range: .*need callbacks=trajectory"):
        train(compose_command("train", [*overrides[:-2], "monitor=val/ate_m"]), tmp_path / "refused")


def _h07_test_module(tiny_dataset, tmp_path: Path) -> PoseDataModule:
    """The tiny dataset's h07 as a prepared test split (64 x 32 frames, five-frame windows)."""
    data = OmegaConf.structured(DataConfig(root=str(tiny_dataset[0]), cache_dir=str(tmp_path / "cache"), test_sequences=[7],
                                           image_size=[64, 32], cache_size=[64, 32], seq_len=5, num_workers=0))
    return PoseDataModule.test_split(data, OmegaConf.structured(ScenarioConfig()), progress=False)


class _Darken(torch.nn.Module):
    """A stand-in dehazer with a visible effect: the encoder sees the frames at 60 % brightness."""

    def forward(self, frames):
        return 0.6 * frames


class _MeanWithPrevious(torch.nn.Module):
    """A stand-in dehazer that reads the previous frame (the mean of each frame and the one before it) and
    records what it was given."""

    previous_frame = True

    def __init__(self):
        super().__init__()
        self.read: list[tuple[torch.Tensor, torch.Tensor | None]] = []

    def forward(self, frames, previous=None):
        self.read.append((frames.clone(), None if previous is None else previous.clone()))
        return 0.5 * (frames + (frames if previous is None else previous))


def test_a_dehazer_that_reads_the_previous_frame_gets_the_streams_last_frame_and_in_evaluation_the_windows(trained, tiny_dataset, tmp_path):
    from duvio.evaluation.trajectories import predict
    from duvio.streaming import StreamingVIO

    task = PoseTask.load_from_checkpoint(trained / "checkpoints" / "last.ckpt", map_location="cpu").eval()
    task.dehazer = _MeanWithPrevious()
    module = _h07_test_module(tiny_dataset, tmp_path)
    predict(task, module, 0, torch.device("cpu"), bf16=False, runs={"model": "both"})
    assert len(task.dehazer.read) == len(module.datasets["test"])  # once per window
    for frames, previous in task.dehazer.read:  # one window of its own water at a time: the first frame stands for its own
        torch.testing.assert_close(previous, torch.cat([frames[:1], frames[:-1]]))
    sequence = load_sequence(tiny_dataset[0], 7)
    raw = aqualoc.read_imu_csv(aqualoc.locate_sequence(tiny_dataset[0], 7).imu_csv)
    cached = module.datasets["test"].frames[0]
    task.dehazer = _MeanWithPrevious()
    stream = StreamingVIO(task, sequence.calibration)
    for stamp, row in list(zip(sequence.timestamps_ns, sequence.frame_rows))[:4]:
        stream.add_frame(int(stamp), np.asarray(cached[row]))
    for k in range(len(raw.timestamps_ns)):
        stream.add_imu(int(raw.timestamps_ns[k]), raw.gyro[k], raw.accel[k])
    read = task.dehazer.read
    assert len(read) == 4 and torch.equal(read[0][1], read[0][0])  # the stream's first frame stands for its own
    for (frame, previous), (before, _) in zip(read[1:], read[:-1]):
        torch.testing.assert_close(previous, before)  # one body of water: the frame that came before, raw


class _Brightness(torch.nn.Module):
    """A pose network that reads its translation off the frames' brightness (and its rotation off the gyro)."""

    def __init__(self, inertial: torch.nn.Module):
        super().__init__()
        self.inertial = inertial  # the trained network's, whose IMU window the streaming grid follows

    def forward(self, frames, imu, state, modality, gyro_rotation):
        mean = frames.mean(dim=(2, 3, 4))  # (B, T)
        translation = torch.stack([mean[:, 1:], -mean[:, :-1], mean[:, 1:] - 0.5 * mean[:, :-1]], dim=-1)
        return torch.cat([translation, gyro_rotation], dim=-1), state


@pytest.mark.parametrize("delivery", ["imu_ahead", "imu_in_bursts", "dehazer_in_front", "bf16", "symmetric_window"])
def test_streaming_frames_and_imu_gives_the_evaluations_motions(delivery, trained, tiny_dataset, tmp_path):
    from duvio.evaluation.trajectories import predict
    from duvio.streaming import StreamingVIO

    task = PoseTask.load_from_checkpoint(trained / "checkpoints" / "last.ckpt", map_location="cpu").eval()
    if delivery == "dehazer_in_front":
        task.net, task.dehazer = _Brightness(task.net.inertial), _Darken()
    module = _h07_test_module(tiny_dataset, tmp_path)
    bf16, symmetric = delivery == "bf16", delivery == "symmetric_window"
    expected = predict(task, module, 0, torch.device("cpu"), bf16=bf16, runs={"model": "both"},
                       time_symmetric="window" if symmetric else "off")["model"]
    if bf16:  # bfloat16 autocast rounds the network's activations: both paths alike, unlike fp32
        assert np.abs(predict(task, module, 0, torch.device("cpu"), bf16=False, runs={"model": "both"})["model"] - expected).max() > 1e-5
    if delivery == "dehazer_in_front":  # the dehazer changes what the network sees, in both paths alike
        task.dehazer = None
        assert np.abs(predict(task, module, 0, torch.device("cpu"), bf16=False, runs={"model": "both"})["model"] - expected).max() > 1e-3
        task.dehazer = _Darken()
    sequence = load_sequence(tiny_dataset[0], 7)
    raw = aqualoc.read_imu_csv(aqualoc.locate_sequence(tiny_dataset[0], 7).imu_csv)
    cached = module.datasets["test"].frames[0]
    window = module.data.seq_len if symmetric else None
    stream = StreamingVIO(task, sequence.calibration, initial_pose=sequence.poses[0], bf16=bf16, symmetric_window=window)
    shift_ns = round(sequence.calibration.timeshift_cam_imu * 1e9)
    steps, k, batches = [], 0, []
    for n, (stamp, row) in enumerate(zip(sequence.timestamps_ns, sequence.frame_rows)):
        batches.append(stream.add_frame(int(stamp), np.asarray(cached[row])))
        if delivery == "imu_in_bursts" and n % 5 != 4 and n != len(sequence.timestamps_ns) - 1:
            continue  # a driver that hands over the IMU every fifth frame: frames wait for their samples
        while k < len(raw.timestamps_ns) and raw.timestamps_ns[k] <= stamp + shift_ns + 20_000_000:  # the IMU runs ahead
            batches.append(stream.add_imu(int(raw.timestamps_ns[k]), raw.gyro[k], raw.accel[k]))
            k += 1
    batches.append(stream.flush())
    steps = [step for batch in batches for step in batch]
    if symmetric:  # the first frame, then a window's pairs at a time, the shorter tail at the end
        sizes = [len(b) for b in batches if b]
        assert sizes[0] == 1 and set(sizes[1:-1]) == {window - 1} and 1 <= sizes[-1] <= window - 1
    assert [s.stamp_ns for s in steps] == list(sequence.timestamps_ns)
    np.testing.assert_allclose(np.stack([s.motion for s in steps[1:]]), expected, atol=2e-3 if bf16 else 2e-5)
    chained = geometry.chain(sequence.poses[0], geometry.vector_to_pose(expected))
    np.testing.assert_allclose(steps[-1].pose, chained[-1], atol=1e-4)
    assert all(s.latency_ms > 0 for s in steps[1:])
    with pytest.raises(ValueError, match="does not follow"):
        stream.add_frame(int(sequence.timestamps_ns[0]), np.asarray(cached[0]))
    with pytest.raises(ValueError, match=f"IMU stamp {int(raw.timestamps_ns[0])} does not follow {int(raw.timestamps_ns[k - 1])}"):
        stream.add_imu(int(raw.timestamps_ns[0]), raw.gyro[0], raw.accel[0])


class _ConstantTranslation(torch.nn.Module):
    """A pose network that moves by a fixed translation with the gyro's rotation, whatever it sees."""

    translation = torch.tensor([0.01, -0.02, 0.03])

    def forward(self, frames, imu, state, modality, gyro_rotation):
        translation = self.translation.expand(*gyro_rotation.shape[:2], 3)
        return torch.cat([translation, gyro_rotation], dim=-1), state


@pytest.mark.parametrize("time_symmetric", ["sequence", "window"])
def test_the_time_symmetric_estimate_cancels_a_constant_bias_and_keeps_the_gyros_rotation(trained, tiny_dataset, tmp_path, time_symmetric):
    from duvio.evaluation.trajectories import predict

    task = PoseTask.load_from_checkpoint(trained / "checkpoints" / "last.ckpt", map_location="cpu").eval()
    task.net = _ConstantTranslation()
    module = _h07_test_module(tiny_dataset, tmp_path)
    windows = []  # the progress callback: once per window, forward and backward
    run = {"runs": {"model": "both"}, "on_window": lambda: windows.append(1)}
    forward = predict(task, module, 0, torch.device("cpu"), bf16=False, **run)["model"]
    assert len(windows) == len(module.datasets["test"]) > 1
    symmetric = predict(task, module, 0, torch.device("cpu"), bf16=False, time_symmetric=time_symmetric, **run)["model"]
    assert len(windows) == 3 * len(module.datasets["test"])
    assert len(symmetric) == len(load_sequence(tiny_dataset[0], 7).poses) - 1
    np.testing.assert_allclose(symmetric[:, 3:], forward[:, 3:], atol=1e-6)  # each pair's own gyro rotation, in order
    # Backwards the network again says +c, i.e. -R c forwards: the mean keeps only (c - R c) / 2, zero without rotation.
    rotation = geometry.vector_to_pose(forward)[:, :3, :3]
    c = _ConstantTranslation.translation.double().numpy()
    np.testing.assert_allclose(symmetric[:, :3], (c - rotation @ c) / 2, atol=1e-6)
    assert np.abs(symmetric[:, :3]).max() < 0.1 * np.abs(c).min()


def test_the_exported_step_and_dehazer_agree_with_pytorch_over_carried_states(trained, tmp_path):
    import onnxruntime

    from duvio.deploy import POSE_INPUTS, PoseStep, export_task, pose_example
    from duvio.models.dehazer import DehazeGenerator

    task = PoseTask.load_from_checkpoint(trained / "checkpoints" / "last.ckpt", map_location="cpu").eval()
    task.dehazer = DehazeGenerator(backbone="mobilenet_v2", decoder_channels=[16, 8, 8, 8, 8]).eval()
    from duvio.cli.export import main as export_main

    run_cli("duvio-export", "--ckpt", str(trained / "checkpoints" / "last.ckpt"), "--out", str(tmp_path / "plain"), cwd=tmp_path)
    assert sorted(p.name for p in (tmp_path / "plain").iterdir()) == ["pose_step.onnx", "pose_step.pt"]
    export_main(["--ckpt", str(trained / "checkpoints" / "last.ckpt"), "--out", str(tmp_path / "script"), "--format", "torchscript"])
    assert [p.name for p in (tmp_path / "script").iterdir()] == ["pose_step.pt"]  # only the format asked for
    with pytest.raises(ValueError, match=r"unknown export formats \['tflite'\]; known: \('onnx', 'torchscript'\)"):
        export_task(task, tmp_path / "none", ("onnx", "tflite"))
    assert not (tmp_path / "none").exists()  # refused before anything was written
    export_task(task, tmp_path / "out")
    step, (frames, imu, gyro, h, c) = PoseStep(task), pose_example(task)
    onnx = onnxruntime.InferenceSession(str(tmp_path / "out" / "pose_step.onnx"))
    scripted = torch.jit.load(str(tmp_path / "out" / "pose_step.pt"))
    g = torch.Generator().manual_seed(0)
    states = {"torch": (h, c), "onnx": (h.numpy(), c.numpy()), "torchscript": (h, c)}
    for _ in range(3):  # the state carried from step to step
        frames, imu = torch.rand(frames.shape, generator=g), torch.randn(imu.shape, generator=g)
        with torch.no_grad():
            expected, *states["torch"] = step(frames, imu, gyro, *states["torch"])
            got_script, *states["torchscript"] = scripted(frames, imu, gyro, *states["torchscript"])
        feed = dict(zip(POSE_INPUTS, (frames.numpy(), imu.numpy(), gyro.numpy(), *states["onnx"])))
        got_onnx, *states["onnx"] = onnx.run(None, feed)
        np.testing.assert_allclose(got_onnx, expected.numpy(), atol=1e-5)
        torch.testing.assert_close(got_script, expected, atol=1e-5, rtol=1e-4)
    np.testing.assert_allclose(states["onnx"][0], states["torch"][0].numpy(), atol=1e-5)
    image = frames[:, 0]
    dehazer = onnxruntime.InferenceSession(str(tmp_path / "out" / "dehazer.onnx"))
    with torch.no_grad():
        np.testing.assert_allclose(dehazer.run(None, {"degraded": image.numpy()})[0], task.dehazer(image).numpy(), atol=1e-5)
        torch.testing.assert_close(torch.jit.load(str(tmp_path / "out" / "dehazer.pt"))(image), task.dehazer(image), atol=1e-5, rtol=1e-4)
    task.dehazer = DehazeGenerator(backbone="mobilenet_v2", decoder_channels=[16, 8, 8, 8, 8], output="affine", previous_frame=True).eval()
    torch.nn.init.normal_(task.dehazer.head.weight, std=0.05)  # off the identity, so that what it reads shows
    export_task(task, tmp_path / "previous", ("onnx",))
    before = torch.rand(image.shape, generator=g)
    dehazer = onnxruntime.InferenceSession(str(tmp_path / "previous" / "dehazer.onnx"))
    assert [i.name for i in dehazer.get_inputs()] == ["degraded", "previous"]
    with torch.no_grad():
        got = dehazer.run(None, {"degraded": image.numpy(), "previous": before.numpy()})[0]
        np.testing.assert_allclose(got, task.dehazer(image, before).numpy(), atol=1e-5)
        assert np.abs(got - task.dehazer(image).numpy()).max() > 1e-4


def test_duvio_stream_replays_a_sequence_to_duvio_evals_trajectory(trained, evaluated, tiny_dataset, tmp_path):
    out, _ = evaluated
    result = run_cli("duvio-stream", "--ckpt", str(trained / "checkpoints" / "last.ckpt"), "--root", str(tiny_dataset[0]), "--sequence", "7",
                     "--out", str(tmp_path / "stream.tum"), cwd=tmp_path)
    report = json.loads(result.stdout[result.stdout.index("{") : result.stdout.index("}") + 1])
    assert report["frames"] == 36 and 0 < report["latency_ms_median"] <= report["latency_ms_p95"] <= report["latency_ms_max"]
    run_cli("duvio-score", str(tmp_path / "stream.tum"), "--gt", str(tiny_dataset[0]), "--sequence", "7", "--out", str(tmp_path / "s"),
            cwd=tmp_path)
    streamed = json.loads((tmp_path / "s" / "metrics.json").read_text())
    expected = load_metrics(out / "metrics.json")[1]["h07"]["original"]["model"]
    assert streamed["ate_rmse_m"] == pytest.approx(expected["ate_rmse_m"], rel=1e-5)
    assert streamed["rpe_trans_m"] == pytest.approx(expected["rpe_trans_m"], rel=1e-5)


def test_duvio_stream_in_realtime_feeds_each_sample_at_its_time(tiny_dataset, monkeypatch):
    """On a fake clock that only sleeping advances: with --realtime each sample goes in at its time on the
    IMU clock after the first, frames included (shifted onto it); without, all at once."""
    from types import SimpleNamespace

    from duvio.cli import stream as stream_cli

    files = aqualoc.locate_sequence(tiny_dataset[0], 7)
    imu = aqualoc.read_imu_csv(files.imu_csv).timestamps_ns
    frames = aqualoc.read_image_csv(files.image_csv, files.image_dir).timestamps_ns
    for realtime in (True, False):
        now, fed = [0.0], []

        def sleep(seconds: float) -> None:
            assert seconds >= 0, "time.sleep refuses a negative wait"
            now[0] += seconds

        monkeypatch.setattr(stream_cli, "time", SimpleNamespace(perf_counter=lambda: now[0], sleep=sleep))
        stream = SimpleNamespace(shift_ns=-40_000_000, add_imu=lambda t, g, a: fed.append((now[0], t, "imu")) or [],
                                 add_frame=lambda t, f: fed.append((now[0], t - 40_000_000, "frame")) or [], flush=lambda: ["tail"])
        assert stream_cli.replay(stream, files, realtime, progress=False) == ["tail"]  # what the last window held, at the end
        assert sorted(t for _, t, kind in fed if kind == "imu") == imu.tolist() and len(fed) == len(imu) + len(frames)
        start = min(imu.min(), frames.min() - 40_000_000)
        expected = [(t - start) / 1e9 if realtime else 0.0 for _, t, _ in fed]
        np.testing.assert_allclose([when for when, _, _ in fed], expected, atol=1e-9)
        assert [t for _, t, _ in fed] == sorted(t for _, t, _ in fed)  # in time order on the IMU clock


def test_duvio_stream_says_when_fewer_than_two_frames_could_be_streamed(trained, dataset_copy, capsys):
    """An IMU recording that stops after 0.02 s leaves every frame after the first without its IMU."""
    from duvio.cli.stream import main as stream_main

    imu_csv = aqualoc.locate_sequence(dataset_copy.parent, 7).imu_csv
    lines = imu_csv.read_text().splitlines(keepends=True)
    imu_csv.write_text("".join(lines[:6]))
    with pytest.raises(SystemExit, match="duvio-stream: error: fewer than two frames were streamed"):
        stream_main(["--ckpt", str(trained / "checkpoints" / "last.ckpt"), "--root", str(dataset_copy.parent), "--sequence", "7"])


def test_duvio_stream_with_a_symmetric_window_gives_every_frame_a_pose_of_its_own(trained, tiny_dataset, tmp_path):
    from duvio.cli.stream import main as stream_main
    from duvio.data.trajectory_files import read_tum

    common = ["--ckpt", str(trained / "checkpoints" / "last.ckpt"), "--root", str(tiny_dataset[0]), "--sequence", "7", "--device", "cpu"]
    stream_main([*common, "--out", str(tmp_path / "forward.tum")])
    stream_main([*common, "--symmetric-window", "5", "--out", str(tmp_path / "window.tum")])
    (t_forward, forward), (t_window, window) = (read_tum(tmp_path / f"{n}.tum") for n in ("forward", "window"))
    frames = len(load_sequence(tiny_dataset[0], 7).timestamps_ns)
    assert len(window) == len(forward) == frames and np.array_equal(t_window, t_forward)  # the tail window too
    np.testing.assert_allclose(window[0], forward[0])  # both start at the first frame's pose
    assert np.abs(window[-1][:3, 3] - forward[-1][:3, 3]).max() > 1e-4  # the backward pass moved the estimate
    with pytest.raises(SystemExit, match="symmetric_window must be 2 frames or more"):
        stream_main([*common, "--symmetric-window", "1"])
