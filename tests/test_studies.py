"""The smallest forms of the paper's studies (experiments/), run end to end on the tiny dataset."""

import json
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

from duvio.evaluation.metrics_file import load_metrics
from duvio.models.dehazer import IdentityDehazer, save_dehazer
from tests.conftest import BIN

REPO = Path(__file__).resolve().parents[1]


def _study(script: str, *args: str, cwd: Path, **env: str) -> str:
    """Runs ``experiments/<script>`` with the venv's commands first on PATH; returns its stdout."""
    environment = {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ['PATH']}", **env}
    result = subprocess.run(["bash", str(REPO / "experiments" / script), *args], cwd=REPO, env=environment,
                            capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stderr[-3000:]
    return result.stdout


def _data(root: Path, cache: Path) -> str:
    return (f"data.root={root} data.cache_dir={cache} data.val_sequences=[7] data.test_sequences=[7] "
            "data.num_workers=0 data.batch_size=4")


@pytest.fixture(scope="module")
def dehazing_effect(tiny_dataset, tmp_path_factory) -> Path:
    """U-VIO (run 0) and DU-VIO (run 1, with the identity as its dehazer) fine-tuned from the study's starting checkpoint, one seed, turbid."""
    folder = tmp_path_factory.mktemp("dehazing_effect")
    save_dehazer(folder / "identity.pt", {"name": "identity"}, IdentityDehazer())
    _study("dehazing_effect/run.sh", str(folder / "identity.pt"), str(folder / "sweep"), cwd=folder,
           SCENARIOS="turbid", SEEDS="0", TRAIN_SEQUENCES="1", FRACTION="1.0",
           EXTRA=_data(tiny_dataset[0], folder / "cache") + " data.seq_len=5 trainer.limit_val_batches=2")
    return folder / "sweep"


def test_the_dehazing_effect_study_compares_uvio_and_duvio_per_third(dehazing_effect):
    text = (dehazing_effect / "per_third.md").read_text()
    rows = [line.split(" | ") for line in text.splitlines() if line.startswith("| trans_rmse_m | turbid | h07 |")]
    assert [row[3] for row in rows] == ["1", "2", "3"] and all(row[-1] == "1 / 1 |" for row in rows)  # the one seed
    # With the identity in front, DU-VIO is U-VIO: same start, same data, same degradations, same numbers.
    assert all(row[6] == "1.000" for row in rows)
    report = (dehazing_effect / "report.md").read_text()
    assert "2 of 2 runs have metrics." in report and report.count("| h07 | turbid | 1 |") == 2
    for name in ("per_third_trans.png", "per_third_rot.png", "report_ate_rmse_m.png"):
        assert (dehazing_effect / name).read_bytes()[:4] == b"\x89PNG"


def test_table3_sets_the_models_beside_the_baselines_and_the_quoted_rows(dehazing_effect):
    printed = subprocess.run([str(BIN / "python"), str(REPO / "experiments/table3_benchmark/table.py"), str(dehazing_effect)],
                             capture_output=True, text=True, check=True).stdout
    for name in ("U-VIO", "DU-VIO", "zero_motion", "mean_motion", "imu_only"):
        assert f"| turbid | {name} | " in printed, name
    assert "| ORB-SLAM3 | 0.0198 | 0.0212 |" in printed and (dehazing_effect / "table3.md").read_text() == printed


def test_the_severity_curve_evaluates_each_model_at_each_severity(dehazing_effect, tiny_dataset, tmp_path):
    uvio = dehazing_effect / "0" / "checkpoints" / "last.ckpt"
    out = tmp_path / "severity"
    printed = _study("severity_curve/run.sh", str(out), f"U-VIO={uvio}", cwd=tmp_path,
                     SEVERITIES="0.0 1.0", EXTRA=_data(tiny_dataset[0], tmp_path / "cache"))
    rows = [line.split(" | ") for line in (out / "severity.md").read_text().splitlines()[2:]]
    assert sorted((r[0].strip("| "), r[2]) for r in rows) == [("U-VIO", "0"), ("U-VIO", "1")]
    for name, _, severity, *cells in rows:  # each row is what that model's evaluation at that severity measured
        measured = load_metrics(out / f"{name.strip('| ')}_severity_{float(severity):.1f}" / "metrics.json")[1]["h07"]["turbid"]["model"]
        assert cells[0] == f"{measured['ate_rmse_m']:.4f}", (name, severity)
    clear, murky = (load_metrics(out / f"U-VIO_severity_{s}" / "metrics.json")[1]["h07"]["turbid"]["model"] for s in ("0.0", "1.0"))
    assert clear["ate_rmse_m"] != murky["ate_rmse_m"]  # the severity reaches the frames
    assert f"{clear['ate_rmse_m']:.4f}" in printed and (out / "severity.png").read_bytes()[:4] == b"\x89PNG"


def test_the_zero_shot_protocol_sets_the_release_with_and_without_a_dehazer_side_by_side(dehazing_effect, tiny_dataset, tmp_path):
    sweep = tmp_path / "zero_shot"
    printed = _study("dehazing_effect/zero_shot.sh", str(sweep), str(dehazing_effect.parent / "identity.pt"), cwd=tmp_path,
                     SEVERITIES="1.0", SEQUENCES="7", EXTRA=f"data.root={tiny_dataset[0]} data.cache_dir={tmp_path / 'cache'} data.num_workers=0")
    table = (sweep / "zero_shot.md").read_text()
    assert table.strip() in printed
    rows = {cells[2]: cells for cells in (line.strip("| ").split(" | ") for line in table.splitlines()[2:])}
    assert set(rows) == {"U-VIO", "DU-VIO identity"}
    assert rows["DU-VIO identity"][4] == "1.000", "the identity in front changes nothing"
    for job in ("0", "1"):  # each row is what its job measured
        metrics = load_metrics(sweep / job / "metrics.json")[1]["h07"]["turbid"]
        overrides = (sweep / job / ".hydra" / "overrides.yaml").read_text()
        name = "U-VIO" if "dehazer_checkpoint=null" in overrides else "DU-VIO identity"
        assert rows[name][3] == f"{sum(metrics['model']['trans_rmse_m']) / 3:.5f}", name
    assert "2 of 2 runs have metrics." in (sweep / "report.md").read_text()
    shrunk = {cells[2]: cells for cells in (line.strip("| ").split(" | ") for line in (sweep / "shrunk_read.md").read_text().splitlines()[2:])}
    assert list(shrunk) == [f"U-VIO x {s}" for s in ("1", "0.8", "0.6", "0.4", "0")] + ["DU-VIO identity"]
    assert shrunk["U-VIO x 1"][3:] == shrunk["DU-VIO identity"][3:] and shrunk["U-VIO x 1"][3] == rows["U-VIO"][3]
    zero_motion = load_metrics(sweep / "0" / "metrics.json")[1]["h07"]["turbid"]["zero_motion"]["trans_rmse_m"]
    assert shrunk["U-VIO x 0"][3] == f"{sum(zero_motion) / 3:.5f}", "shrunk to nothing, the read is the no-motion answer"


def test_the_water_terms_take_one_term_out_per_water_and_set_each_dehazer_beside_u_vio(dehazing_effect, tiny_dataset, tmp_path):
    out = tmp_path / "water"
    printed = _study("dehazing_effect/water_terms.sh", str(out), str(dehazing_effect.parent / "identity.pt"), cwd=tmp_path,
                     SEQUENCES="7", WATERS="all_terms medium_only",
                     EXTRA=f"data.root={tiny_dataset[0]} data.cache_dir={tmp_path / 'cache'} data.num_workers=0")
    table = (out / "water_terms.md").read_text()
    assert table.strip() in printed
    rows = {(cells[0], cells[1]): cells for cells in (line.strip("| ").split(" | ") for line in table.splitlines()[2:])}
    assert set(rows) == {(w, m) for w in ("all_terms", "medium_only") for m in ("U-VIO", "DU-VIO identity")}
    for water in ("all_terms", "medium_only"):
        assert rows[(water, "DU-VIO identity")][6] == "1.000", "the identity in front changes nothing"
        for job in ("0", "1"):  # each cell is what its job measured, under its water
            overrides = (out / water / job / ".hydra" / "overrides.yaml").read_text()
            assert ("water.snow_particles=0" in overrides) == (water == "medium_only")
            name = "U-VIO" if "dehazer_checkpoint=null" in overrides else "DU-VIO identity"
            errors = load_metrics(out / water / job / "metrics.json")[1]["h07"]["turbid"]["model"]["trans_rmse_m"]
            assert rows[(water, name)][3] == f"{sum(errors) / 3:.4f}"
    assert rows[("all_terms", "U-VIO")][3] != rows[("medium_only", "U-VIO")][3], "taking the terms out changes the frames"


def test_table1_trains_and_evaluates_each_backbone(tiny_dataset, tmp_path):
    out = tmp_path / "table1"
    _study("table1_backbones/run.sh", str(out), cwd=tmp_path, BACKBONES="mobilenet_v2",
           EXTRA=f"data.root={tiny_dataset[0]} data.cache_dir={tmp_path / 'cache'} data.val_sequences=[7] data.test_sequences=[7] data.num_workers=0",
           TRAIN_EXTRA="data.train_sequences=[1] data.image_size=[64,32] data.cache_size=[64,32] trainer.max_epochs=1 "
                       "trainer.limit_train_batches=2 trainer.limit_val_batches=2 gap_frames=2 dehazer.decoder_channels=[32,16,16,8,8] "
                       "dehazer.disc_width=8")
    report = (out / "report.md").read_text()
    for name in ("0_mobilenet_v2", "identity", "dark_channel_prior"):
        assert f"| {name} | test frames | turbid | " in report, name
    psnr = load_metrics(out / "0_mobilenet_v2" / "metrics.json")[1]["turbid"]["model"]["psnr"]
    assert f"| 0_mobilenet_v2 | test frames | turbid | 1 | {psnr:.4g} ± 0 |" in report
    table2 = subprocess.run([str(BIN / "python"), str(REPO / "experiments/table2_dehazers/table.py"), str(out / "0_mobilenet_v2")],
                            capture_output=True, text=True, check=True).stdout
    assert "| method | original | distortion | turbid |" in table2 and "| ours | " in table2 and f"{psnr:.2f} / " in table2
    assert "| FFA-Net | 24.94 |" in table2  # quoted, labelled as such


def test_the_motion_summary_says_where_the_model_beats_both_trivial_answers(tmp_path):
    def methods(model_thirds: list[float], model_ate: float) -> dict:
        trivial = {"trans_rmse_m": [0.002, 0.004, 0.004], "ate_rmse_m": 0.2, "gt_rpe_rot_deg": 1.0}
        model = {"trans_rmse_m": model_thirds, "ate_rmse_m": model_ate, "gt_rpe_rot_deg": 1.0}
        return {"model": model, "vision_only": model, "inertial_only": model, "imu_only": trivial,
                "mean_motion": trivial, "zero_motion": trivial}

    cases = {"h08": methods([0.001, 0.002, 0.002], 0.1),  # every third and the ATE
             "h10": methods([0.0025, 0.003, 0.0035], 0.1),  # the first third lost, the whole sequence won
             "h01": methods([0.001, 0.002, 0.002], 0.3)}  # the ATE lost
    (tmp_path / "seed0").mkdir()
    (tmp_path / "seed0" / "metrics.json").write_text(json.dumps({s: {"original": m} for s, m in cases.items()}))
    printed = subprocess.run([str(BIN / "python"), str(REPO / "experiments/motion_from_images/summary.py"), "original",
                              str(tmp_path / "seed0")], capture_output=True, text=True, check=True).stdout
    verdicts = dict(line.strip("| ").split(" | ") for line in printed.splitlines()[-3:])
    assert verdicts == {"h08": "50 %, all, rot 1.00", "h10": "4 %, whole, rot 1.00", "h01": "50 %, no, rot 1.00"}


def test_the_robust_motion_criteria_hold_where_the_ratios_say(tmp_path):
    def methods(model_thirds: list[float], vision_thirds: list[float], turbid_thirds: list[float]) -> dict:
        def method(thirds, ate=0.2, rot=1.0):
            return {"trans_rmse_m": thirds, "ate_rmse_m": ate, "gt_rpe_rot_deg": rot}
        trivial = method([0.004, 0.004, 0.004], ate=0.4)
        original = {"model": method(model_thirds), "vision_only": method(vision_thirds), "inertial_only": trivial,
                    "imu_only": method([0.1, 0.1, 0.1], rot=1.0), "zero_motion": trivial, "mean_motion": trivial,
                    "survey_prior": method([0.004, 0.004, 0.002], ate=0.4)}
        return {"original": original, "turbid": {**original, "model": method(turbid_thirds)}}

    cases = {"h01": methods([0.002, 0.002, 0.002], [0.002, 0.002, 0.002], [0.003] * 3),  # its last third at 1.0x the prior
             "h90": methods([0.002, 0.002, 0.002], [0.001, 0.001, 0.001], [0.001] * 3)}  # vision alone better; turbid not worse
    (tmp_path / "seed0").mkdir()
    (tmp_path / "seed0" / "metrics.json").write_text(json.dumps(cases))
    printed = subprocess.run([str(BIN / "python"), str(REPO / "experiments/robust_motion/criteria.py"), str(tmp_path / "seed0")],
                             capture_output=True, text=True, check=True).stdout
    rows = {line.split(" | ")[0].strip("| "): line.split(" | ")[2:] for line in printed.splitlines() if line.startswith("| h")}
    assert [float(v) for v in rows["h01"][:6]] == [0.5, 0.5, pytest.approx(0.6, abs=1e-3), 0.5, 1.0, 1.0]
    assert rows["h90"][4] == "" and float(rows["h90"][5]) == 2.0
    counts = {line[2:].split(":")[0]: line.split(": ")[1] for line in printed.splitlines() if line.startswith("- ")}
    assert counts == {"beats trivial": "2 of 2 (sequence, seed) pairs", "fusion": "1 of 2 (sequence, seed) pairs",
                      "rotation": "2 of 2 (sequence, seed) pairs", "surveys": "0 of 1 (sequence, seed) pairs",
                      "turbid hurts": "1 of 2 (sequence, seed) pairs"}


def test_the_robust_motion_summary_counts_one_models_sequences_over_its_runs_and_refuses_one_twice(tmp_path):
    def sequence(model: float, vision: float) -> dict:
        def method(rmse, ate=0.2):
            return {"trans_rmse_m": [rmse] * 3, "ate_rmse_m": ate, "gt_rpe_rot_deg": 1.0}
        trivial = method(0.004, ate=0.4)
        return {"original": {"model": method(model), "vision_only": method(vision), "inertial_only": trivial,
                             "imu_only": method(0.1), "zero_motion": trivial, "mean_motion": trivial, "survey_prior": trivial}}

    (tmp_path / "first.json").write_text(json.dumps({"h90": sequence(0.002, 0.002), "h91": sequence(0.005, 0.004)}))
    (tmp_path / "second.json").write_text(json.dumps({"h95": sequence(0.00209, 0.002)}))  # fusion 1.045: inside the bar
    script = str(REPO / "experiments/robust_motion/criteria.py")
    first, second = tmp_path / "first.json", tmp_path / "second.json"
    printed = subprocess.run([str(BIN / "python"), script, "--summary", f"one={first},{second}", f"two={second}"],
                             capture_output=True, text=True, check=True).stdout
    assert printed.splitlines()[2:] == ["| one | 2 / 3 | 2 / 3 | 1.250 (h91) | h91 |",  # h91 loses to the trivial answers and its vision
                                        "| two | 1 / 1 | 1 / 1 | 1.045 (h95) | - |"]
    for wrong, why in (([f"one={first},{first}"], "h90 is in more than one of"), ([str(first)], "takes NAME=RUN")):
        refused = subprocess.run([str(BIN / "python"), script, "--summary", *wrong], capture_output=True, text=True)
        assert refused.returncode != 0 and why in refused.stderr
    mixed = subprocess.run([str(BIN / "python"), script, str(first), str(second)], capture_output=True, text=True)
    assert mixed.returncode != 0 and f"{second} evaluated other sequences than {first}" in mixed.stderr


def test_the_validation_curve_lists_each_runs_val_loss_per_epoch(tmp_path):
    from torch.utils.tensorboard import SummaryWriter

    for run, losses in {"long": [5e-4, 2e-4, 8e-5], "short": [6e-4]}.items():
        with SummaryWriter(str(tmp_path / run / "tensorboard")) as writer:
            for step, loss in enumerate(losses):
                writer.add_scalar("val/loss", loss, 100 * step)
                writer.add_scalar("train/loss", 1.0, 100 * step)  # not the validation loss: left out
    printed = subprocess.run([str(BIN / "python"), str(REPO / "experiments/quickstart_vs_baselines/val_curve.py"),
                              str(tmp_path / "long"), str(tmp_path / "short")], capture_output=True, text=True, check=True).stdout
    cells = [[cell.strip() for cell in line.split("|")[1:-1]] for line in printed.splitlines() if line.startswith(f"| {tmp_path}")]
    rows = {row[0]: row[1:] for row in cells}
    assert rows == {str(tmp_path / "long"): ["5.00", "2.00", "0.80"], str(tmp_path / "short"): ["6.00", "", ""]}
    assert printed.splitlines()[0] == "| run | 1 | 2 | 3 |"


@pytest.mark.slow
def test_the_paper_protocol_pairs_each_arm_with_uvio_of_the_same_seed(tiny_dataset, tmp_path):
    """One seed, turbid at 1.0, two training steps per arm on the tiny dataset (about 3 min): every arm
    trains and tests, and each ratio is the one its jobs measured."""
    from duvio.models.dehazer import build_dehazer

    spec = {"name": "generator", "backbone": "mobilenet_v2", "decoder_channels": [16, 8, 8, 8, 8], "output": "affine",
            "frames": {"image_size": [128, 96], "cache_size": None}}
    save_dehazer(tmp_path / "start.pt", spec, build_dehazer(spec))
    sweep = tmp_path / "protocol"
    printed = _study("dehazing_effect/paper_protocol.sh", str(tmp_path / "start.pt"), str(sweep), cwd=tmp_path,
                     SEEDS="0", SEVERITIES="1.0", SCENARIOS="turbid",
                     EXTRA=_data(tiny_dataset[0], tmp_path / "cache") + " data.train_sequences=[1] data.seq_len=5 "
                           "trainer.limit_train_batches=2 trainer.limit_val_batches=1")
    rows = {cells[3]: cells for cells in (line.strip("| ").split(" | ") for line in printed.splitlines()) if cells[0] == "turbid"}
    assert set(rows) == {f"{arm} / U-VIO" for arm in ("duvio", "e2e", "control", "aa")} | {"e2e / control"}
    assert all(row[2] == "h07" and row[1] == "1.0" for row in rows.values())

    def error(arm: str) -> float:
        (job,) = [p for p in (sweep / arm).iterdir() if p.name.isdigit()]
        return sum(load_metrics(job / "metrics.json")[1]["h07"]["turbid"]["model"]["trans_rmse_m"]) / 3

    for arm in ("duvio", "e2e", "control", "aa"):
        ratio = error(arm) / error("uvio")
        assert rows[f"{arm} / U-VIO"][4:6] == [f"{ratio:.3f}", f"{int(ratio < 1)} of 1"], arm
    assert rows["e2e / control"][4] == f"{error('e2e') / error('control'):.3f}"
    assert (sweep / "paired.md").read_text().strip() in printed
    for arm in ("uvio", "duvio", "e2e", "control", "aa"):
        assert "1 of 1 runs have metrics." in (sweep / arm / "report.md").read_text()
    seeds = {arm: (next((sweep / arm).glob("0/.hydra/overrides.yaml"))).read_text() for arm in ("uvio", "aa")}
    assert "seed=0" in seeds["uvio"] and "seed=100" in seeds["aa"]  # the A/A pair: another seed


def test_the_paper_protocol_trains_again_only_the_arms_not_finished_with_the_same_overrides(tmp_path):
    """Run again into its folder, the protocol keeps each arm that finished with the same overrides (the
    commands it calls are stand-ins that log their sweep folder)."""
    fakes, log = tmp_path / "bin", tmp_path / "calls.log"
    fakes.mkdir()
    for command, does in (("duvio-train", 'last=${@: -1}; mkdir -p "${last#hydra.sweep.dir=}"'), ("duvio-report", ""), ("python", "")):
        (fakes / command).write_text(f'#!/usr/bin/env bash\necho "{command} ${{@: -1}}" >> {log}\n{does}\n')
        (fakes / command).chmod(0o755)
    sweep = tmp_path / "protocol"

    def protocol(arms: str, seeds: str = "0") -> list[str]:
        log.unlink(missing_ok=True)
        env = {**os.environ, "PATH": f"{fakes}{os.pathsep}{os.environ['PATH']}", "ARMS": arms, "SEEDS": seeds}
        subprocess.run(["bash", str(REPO / "experiments/dehazing_effect/paper_protocol.sh"), "start.pt", str(sweep)],
                       cwd=tmp_path, env=env, capture_output=True, text=True, check=True)
        return [line.split()[1].removeprefix("hydra.sweep.dir=") for line in log.read_text().splitlines() if line.startswith("duvio-train")]

    assert protocol("uvio duvio") == [f"{sweep}/uvio", f"{sweep}/duvio"]
    assert protocol("uvio duvio aa") == [f"{sweep}/aa"], "the finished arms are kept"
    assert protocol("uvio duvio aa", seeds="0,1") == [f"{sweep}/{arm}" for arm in ("uvio", "duvio", "aa")], "other seeds: trained again"
    (sweep / "uvio" / "protocol_args.txt").unlink()  # stopped before its report
    assert protocol("uvio", seeds="0,1") == [f"{sweep}/uvio"]


def _protocol_run(folder: Path, measured: dict[str, dict[int, float]]) -> Path:
    """A ``paper_protocol.sh`` folder whose arm ``A``'s job with seed ``S`` measured h07's translation RMSE
    ``measured[A][S]`` in every third (the other numbers: a committed protocol run's)."""
    template = json.loads((REPO / "experiments/dehazing_effect/results/paper_protocol_e2e_control/metrics_uvio.json").read_text())
    for arm, by_seed in measured.items():
        for job, (seed, error) in enumerate(by_seed.items()):
            run = folder / arm / str(job)
            (run / ".hydra").mkdir(parents=True)
            (run / ".hydra" / "overrides.yaml").write_text(f"- scenario.severity=1.0\n- seed={seed}\n")
            turbid = template["results"]["h07"]["turbid"]
            model = {**turbid["model"], "trans_rmse_m": [error] * 3}
            (run / "metrics.json").write_text(json.dumps({**template, "results": {"h07": {"turbid": {**turbid, "model": model}}}}))
    return folder


def test_the_paired_table_pools_protocol_runs_pairing_seeds_only_within_each_run(tmp_path):
    first = _protocol_run(tmp_path / "first", {"uvio": {0: 1.0, 1: 2.0}, "e2e": {0: 0.9, 1: 2.2}, "control": {0: 0.8}, "aa": {100: 1.1},
                                                   "both": {1: 1.5}, "both_e2e": {0: 0.7}})
    second = _protocol_run(tmp_path / "second", {"uvio": {0: 4.0}, "e2e": {0: 2.0}})  # seed 0 again, on another day
    script = str(REPO / "experiments/dehazing_effect/paired.py")
    printed = subprocess.run([str(BIN / "python"), script, str(first), str(second)], capture_output=True, text=True, check=True).stdout
    rows = {cells[3]: cells[4:] for cells in (line.strip("| ").split(" | ") for line in printed.splitlines()) if cells[0] == "turbid"}
    assert rows == {"e2e / U-VIO": ["0.833", "2 of 3", "0.500 - 1.100"], "control / U-VIO": ["0.800", "1 of 1", "0.800 - 0.800"],
                    "aa / U-VIO": ["1.100", "0 of 1", "1.100 - 1.100"], "e2e / control": ["1.125", "0 of 1", "1.125 - 1.125"],
                    "both / U-VIO": ["0.750", "1 of 1", "0.750 - 0.750"], "both_e2e / U-VIO": ["0.700", "1 of 1", "0.700 - 0.700"]}
    assert not (first / "paired.md").exists()  # several folders: written only where --out says
    subprocess.run([str(BIN / "python"), script, str(first), "--out", str(tmp_path / "one.md")], capture_output=True, check=True)
    assert "| turbid | 1.0 | h07 | e2e / U-VIO | 1.000 | 1 of 2 | 0.900 - 1.100 |" in (tmp_path / "one.md").read_text()
    (tmp_path / "no_uvio" / "e2e").mkdir(parents=True)
    refused = subprocess.run([str(BIN / "python"), script, str(tmp_path / "no_uvio")], capture_output=True, text=True)
    assert refused.returncode != 0 and "no finished U-VIO job" in refused.stderr


def test_the_committed_paired_tables_are_what_paired_py_reads_from_the_committed_metrics():
    results = REPO / "experiments/dehazing_effect/results"
    folders = sorted(p.parent for p in results.glob("paper_protocol*/paired.md"))
    assert folders, "no committed paper-protocol results"
    for folder in folders:
        printed = subprocess.run([str(BIN / "python"), str(REPO / "experiments/dehazing_effect/paired.py"), str(folder), "--out", os.devnull],
                                 capture_output=True, text=True, check=True).stdout
        assert printed == (folder / "paired.md").read_text(), folder.name


def test_the_committed_robust_motion_tables_are_what_tables_sh_makes_of_the_committed_runs(tmp_path):
    import shutil

    committed = REPO / "experiments/robust_motion/results"
    shutil.copytree(committed, tmp_path / "results")
    for table in ("forward.md", "window.md", "h95_h99.md", "summary.md"):
        (tmp_path / "results" / table).unlink()
    _study("robust_motion/tables.sh", str(tmp_path / "results"), cwd=REPO)
    for table in ("forward.md", "window.md", "h95_h99.md", "summary.md"):
        assert (tmp_path / "results" / table).read_text() == (committed / table).read_text(), table

def _translating(steps: np.ndarray, height: float = 0.0) -> np.ndarray:
    """(N + 1, 4, 4) poses without rotation at ``height`` whose per-frame translations are the (N, 3) ``steps``."""
    poses = np.tile(np.eye(4), (len(steps) + 1, 1, 1))
    poses[1:, :3, 3] = np.cumsum(steps, 0)
    poses[:, 2, 3] += height
    return poses


def test_the_scale_response_renders_the_asked_motion_and_reads_it_per_condition(tmp_path):
    import importlib.util

    from scipy.spatial.transform import Rotation

    from duvio import geometry

    spec = importlib.util.spec_from_file_location("scale_response", REPO / "experiments/robust_motion/scale_response.py")
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    poses = study.window_poses(0.02, 1.0, 1.5, 5, np.random.default_rng(0))
    relative = np.linalg.inv(poses[:-1]) @ poses[1:]
    half = np.radians(0.5)  # each step runs along the chord: ahead and to the side by half the turn
    np.testing.assert_allclose(relative[:, :3, 3], np.tile([0.02 * np.cos(half), -0.02 * np.sin(half), 0.0], (4, 1)), atol=1e-12)
    np.testing.assert_allclose(Rotation.from_matrix(relative[:, :3, :3]).as_rotvec(), np.tile([0, 0, -np.radians(1.0)], (4, 1)), atol=1e-12)
    np.testing.assert_allclose(poses[:, 2, 3], 1.5)  # camera z points down: a left turn is a negative turn about it
    assert np.allclose(poses[:, :3, :3] @ [0, 0, 1], [0, 0, -1])  # level, looking straight down
    assert geometry.path_length(poses) == pytest.approx(0.08)

    out = tmp_path / "rows.json"
    printed = subprocess.run([str(BIN / "python"), str(REPO / "experiments/robust_motion/scale_response.py"),
                              str(REPO / "experiments/motion_from_images/uvio_motion.ckpt"), "--speeds", "0.01", "0.03",
                              "--turns", "0", "--windows", "1", "--frames", "3", "--json", str(out)],
                             capture_output=True, text=True, check=True).stdout
    rows = json.loads(out.read_text())["rows"]
    assert [(r["speed_m_per_frame"], r["turn_deg_per_frame"], r["pairs"]) for r in rows] == [(0.01, 0.0, 2), (0.03, 0.0, 2)]
    assert all(r["read_over_true"] > 0.5 for r in rows)  # the release reads motion ahead as motion ahead
    assert [line.split(" | ")[:3] for line in printed.splitlines() if line.startswith("| 0.0")] == [["| 0.01", "2.0", "0.0"], ["| 0.03", "2.0", "0.0"]]


def test_the_scale_by_altitude_is_each_bins_least_squares_ratio_and_skips_slow_and_thin_bins(tmp_path):
    from duvio.data.trajectory_files import write_tum

    def track(ahead: list[float], height: float) -> np.ndarray:
        return _translating(np.column_stack([ahead, np.zeros((len(ahead), 2))]), height)

    folder = tmp_path / "run" / "trajectories"
    true_steps = [0.02] * 30 + [0.001] * 10  # the last ten pairs barely move: left out
    for name, height, gain in (("h92", 1.4, 1.3), ("h97", 2.6, 0.8)):
        read_steps = [gain * step for step in true_steps[:30]] + [0.01] * 10  # ten-fold over-reads while slow
        times = np.arange(len(true_steps) + 1) / 20.0
        write_tum(folder / f"{name}_original_gt.tum", times, track(true_steps, height))
        write_tum(folder / f"{name}_original_est.tum", times, track(read_steps, height))
    write_tum(folder / "h98_original_gt.tum", times[:11], track(true_steps[:10], 1.4))  # ten pairs: too few for a bin
    write_tum(folder / "h98_original_est.tum", times[:11], track(true_steps[:10], 1.4))
    printed = subprocess.run([str(BIN / "python"), str(REPO / "experiments/robust_motion/scale_by_altitude.py"), str(tmp_path / "run"),
                              "h92", "h97", "h98", "--edges", "1.2", "2.0", "2.8"], capture_output=True, text=True, check=True).stdout
    assert printed.splitlines()[-3:] == ["| h92 | 1.30 (30) |  |", "| h97 |  | 0.80 (30) |", "| h98 |  |  |"]


def test_the_turn_acceleration_is_speed_times_turn_rate_over_the_turning_pairs(tmp_path):
    from scipy.spatial.transform import Rotation

    from duvio.data.trajectory_files import write_tum
    from duvio.geometry import make_pose

    rate, speed, turn = 20.0, 0.4, np.radians(20.0)  # 0.4 m/s on a circle at 20 deg/s, then 20 pairs straight
    heading = np.concatenate([np.arange(41) * turn / rate, np.full(20, 40 * turn / rate)])
    step = np.where(np.arange(61) < 41, 2 * speed / turn * np.sin(turn / rate / 2), speed / rate)  # each step along the chord
    position = np.zeros((61, 3))
    for k in range(1, 61):
        middle = 0.5 * (heading[k - 1] + heading[k]) if k < 41 else heading[k]
        position[k] = position[k - 1] + step[k] * np.array([np.cos(middle), np.sin(middle), 0.0])
    poses = np.stack([make_pose(Rotation.from_euler("z", h).as_matrix(), p) for h, p in zip(heading, position)])
    write_tum(tmp_path / "run" / "trajectories" / "h92_original_gt.tum", np.arange(61) / rate, poses)
    printed = subprocess.run([str(BIN / "python"), str(REPO / "experiments/robust_motion/turn_acceleration.py"), str(tmp_path / "run"),
                              "h92", "--accel-bias", "0.03"], capture_output=True, text=True, check=True).stdout
    cells = printed.splitlines()[-1].split(" | ")
    centripetal = speed * turn
    assert cells[1:] == ["40", f"{speed:.3f}", "20.0", f"{centripetal:.4f}", f"{0.03 / centripetal:.2f}",
                         f"{9.81 * np.sin(np.radians(1.0)) / centripetal:.2f} |"]


def _sweep_overrides(dehazer: str) -> str:
    """The overrides.yaml of a zero_shot.sh job at severity 1.0 with ``dehazer``."""
    return f"- dehazer_checkpoint={dehazer}\n- severity=1.0\n"


def _zero_shot_job(folder: Path, overrides: str, truths: dict[str, np.ndarray], read) -> None:
    """One fake evaluation job under ``turbid`` (``overrides``: the lines of its overrides.yaml): per sequence
    the true and the read (``read(steps)``) trajectory."""
    from duvio.data.trajectory_files import write_tum
    from duvio.evaluation.metrics_file import write_metrics

    (folder / ".hydra").mkdir(parents=True)
    (folder / ".hydra" / "overrides.yaml").write_text(overrides)
    for sequence, steps in truths.items():
        times = np.arange(len(steps) + 1) / 20.0
        write_tum(folder / "trajectories" / f"{sequence}_turbid_gt.tum", times, _translating(steps))
        write_tum(folder / "trajectories" / f"{sequence}_turbid_est.tum", times, _translating(read(steps)))
    write_metrics(folder / "metrics.json", "pose",
                  {s: {"turbid": {"model": {"trans_rmse_m": [0.01] * 3, "rot_rmse_deg": [0.1] * 3, "ate_rmse_m": 0.1}}} for s in truths})


def test_the_motion_read_fits_each_models_gain_and_bias_over_its_sequences(tmp_path):
    rng = np.random.default_rng(0)
    truths = {"h01": 0.012 + 0.003 * rng.standard_normal((50, 3)), "h09": -0.012 + 0.003 * rng.standard_normal((50, 3))}
    for run, dehazer, bias in (("u", "null", -0.004), ("du", "/d/dehazer_pose_features.pt", 0.003), ("own", "/runs/prev_s0/dehazer.pt", 0.001)):
        _zero_shot_job(tmp_path / run, _sweep_overrides(dehazer), truths, lambda steps, bias=bias: 0.5 * steps + bias)  # half of each step, plus a bias
    printed = subprocess.run([str(BIN / "python"), str(REPO / "experiments/dehazing_effect/motion_read.py"), str(tmp_path)],
                             capture_output=True, text=True, check=True).stdout
    rows = [line.split(" | ") for line in printed.splitlines()[2:]]
    assert [row[1:4] for row in rows] == [["U-VIO", "0.50 / 0.50 / 0.50", "-4.0 / -4.0 / -4.0"],
                                          ["DU-VIO dehazer_pose_features", "0.50 / 0.50 / 0.50", "+3.0 / +3.0 / +3.0"],
                                          ["DU-VIO prev_s0", "0.50 / 0.50 / 0.50", "+1.0 / +1.0 / +1.0"]]  # a training's own file: its folder
    h09 = 1e3 * truths["h09"][:, 0].mean()
    assert rows[0][5] == f"{0.5 * h09 - 4.0:+.1f} ({h09:+.1f}) |"


def test_the_motion_read_names_each_protocol_arm_by_its_seed_and_takes_several_sweeps(tmp_path):
    truths = {"h01": 0.012 + 0.003 * np.random.default_rng(2).standard_normal((50, 3))}
    for arm, seed, dehazer, bias in (("duvio", 3, "/d/dehazer_flakes.pt", 0.002), ("uvio", 3, None, -0.001), ("uvio", 1, None, 0.0)):
        lines = f"- scenario.severity=0.5\n- seed={seed}\n" + (f"- dehazer.checkpoint={dehazer}\n" if dehazer else "")
        _zero_shot_job(tmp_path / f"s{seed}" / arm / "0", lines, truths, lambda steps, bias=bias: steps + bias)
    printed = subprocess.run([str(BIN / "python"), str(REPO / "experiments/dehazing_effect/motion_read.py"),
                              *(str(tmp_path / f"s{seed}" / arm) for seed, arm in ((3, "duvio"), (3, "uvio"), (1, "uvio")))],
                             capture_output=True, text=True, check=True).stdout
    rows = [line.split(" | ") for line in printed.splitlines()[2:]]
    assert [row[:4] for row in rows] == [["| 0.5", "U-VIO seed 1", "1.00 / 1.00 / 1.00", "+0.0 / +0.0 / +0.0"],
                                         ["| 0.5", "U-VIO seed 3", "1.00 / 1.00 / 1.00", "-1.0 / -1.0 / -1.0"],
                                         ["| 0.5", "DU-VIO dehazer_flakes seed 3", "1.00 / 1.00 / 1.00", "+2.0 / +2.0 / +2.0"]]
    assert not list(tmp_path.rglob("motion_read.md"))  # several folders: printed only


def test_the_shrunk_read_scores_u_vios_read_times_each_factor_beside_each_dehazer(tmp_path):
    from duvio.evaluation.metrics import subsequence_rmse

    rng = np.random.default_rng(1)
    truths = {"h01": 0.01 + 0.002 * rng.standard_normal((60, 3))}
    noise = 0.02 * rng.standard_normal((60, 3))
    _zero_shot_job(tmp_path / "u", _sweep_overrides("null"), truths, lambda steps: steps + noise)  # the truth under a loud noise
    _zero_shot_job(tmp_path / "du", _sweep_overrides("/d/dehazer_every_way.pt"), truths, lambda steps: 0.5 * steps)
    printed = subprocess.run([str(BIN / "python"), str(REPO / "experiments/dehazing_effect/shrunk_read.py"), str(tmp_path), "--shrink", "1", "0.5", "0"],
                             capture_output=True, text=True, check=True).stdout
    rows = {row[2]: row[3:] for row in (line.split(" | ") for line in printed.splitlines()[2:])}
    assert list(rows) == ["U-VIO x 1", "U-VIO x 0.5", "U-VIO x 0", "DU-VIO dehazer_every_way"]

    def rmse(read: np.ndarray) -> float:
        vectors = [np.hstack([x, np.zeros_like(x)]) for x in (read, truths["h01"])]
        return float(np.mean(subsequence_rmse(*vectors)[0]))

    raw = rmse(truths["h01"] + noise)
    for model, read in (("U-VIO x 1", truths["h01"] + noise), ("U-VIO x 0.5", 0.5 * (truths["h01"] + noise)),
                        ("U-VIO x 0", 0 * noise), ("DU-VIO dehazer_every_way", 0.5 * truths["h01"])):
        assert float(rows[model][0]) == pytest.approx(rmse(read), abs=1e-5)
        assert float(rows[model][1]) == pytest.approx(rmse(read) / raw, abs=1e-3)
    assert float(rows["U-VIO x 0.5"][0]) < raw  # under that noise, reading half the motion scores better per frame
    assert float(rows["U-VIO x 0.5"][2].rstrip(" |")) > float(rows["U-VIO x 1"][2].rstrip(" |")), "and drifts further"


def test_the_natural_bounds_undo_a_veil_blind_when_the_frame_holds_a_black_and_any_gain_given_the_clean_frame():
    import importlib.util

    import torch

    spec = importlib.util.spec_from_file_location("natural_bounds", REPO / "experiments/dehazing_effect/natural_bounds.py")
    bounds = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bounds)
    clean = torch.rand(2, 1, 24, 32)
    clean[:, :, :4] = 0.0  # a sixth of each frame is black
    mean = clean.mean(dim=(1, 2, 3), keepdim=True)
    veiled = mean + 0.4 * (clean - mean)  # contrast lost about the mean, as after the auto-gain
    assert torch.allclose(bounds.black_point(veiled), clean, atol=1e-5)
    assert torch.allclose(bounds.oracle_affine(0.3 * clean + 0.5, clean), clean, atol=1e-5)
    lifted = clean.clone()
    lifted[:, :, :4] = 0.2  # a clean frame without a black: the blind stretch changes it all the same
    assert not torch.allclose(bounds.black_point(lifted), lifted, atol=1e-2)


def _dehazing_study(name: str, monkeypatch=None):
    """The study ``experiments/dehazing_effect/<name>.py`` as a module; with ``monkeypatch`` it can import its
    siblings (as when run as a script), and the scenarios it registers go with the test."""
    import importlib.util

    import duvio.scenarios

    if monkeypatch is not None:
        monkeypatch.syspath_prepend(str(REPO / "experiments/dehazing_effect"))
        monkeypatch.setattr(duvio.scenarios, "SCENARIOS", dict(duvio.scenarios.SCENARIOS))
    spec = importlib.util.spec_from_file_location(name, REPO / f"experiments/dehazing_effect/{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _oracle_inversion():
    return _dehazing_study("oracle_inversion")


def test_the_oracle_inversion_gives_back_the_clean_frames_where_only_the_medium_stands_in_the_way():
    import torch
    from omegaconf import OmegaConf

    from duvio.config import WaterConfig
    from duvio.scenarios import RandomTurbidWater

    oracle = _oracle_inversion()
    clean = 0.1 + 0.8 * torch.rand(2, 3, 1, 48, 64)
    medium_only = OmegaConf.merge(OmegaConf.structured(WaterConfig()), {"read_std": 0.0, "shot_std": 0.0, "snow_particles": 0,
                                                                        "forward_scatter": [0.0, 0.0]})
    torch.manual_seed(0)
    turbid = RandomTurbidWater(0.75, medium_only)
    degraded = turbid(clean)
    torch.manual_seed(0)
    inverter = oracle.OracleInversion(0.75, medium_only, floor=0.0)
    restored = inverter(clean)
    torch.manual_seed(0)
    transmission = inverter.medium(clean, inverter.draw(clean))[0].view(2, 3, 1, 48, 64)
    clear = transmission > 0.05
    assert (degraded - clean).abs()[clear].mean() > 0.05, "the water changed the frames"
    assert torch.allclose(restored[clear], clean[clear], atol=1e-4), "and the inversion with its own draws undoes it"
    noisy_medium = OmegaConf.merge(medium_only, {"read_std": 0.02, "shot_std": 0.04})
    torch.manual_seed(0)
    denoised = oracle.OracleInversion(0.75, noisy_medium, floor=0.0, noise=False)(clean)
    assert torch.allclose(denoised[clear], clean[clear], atol=1e-4), "without the noise, the same windows come back"
    snowy = OmegaConf.merge(medium_only, {"snow_particles": 250})
    torch.manual_seed(0)
    assert not torch.allclose(oracle.OracleInversion(0.75, snowy, floor=0.0)(clean)[clear], clean[clear], atol=1e-2), "the snow stays"
    torch.manual_seed(0)
    snow_removed = oracle.OracleInversion(0.75, snowy, floor=0.0, snow=False)(clean)
    assert torch.allclose(snow_removed[clear], clean[clear], atol=1e-4), "unless the oracle takes it out"
    every_term = OmegaConf.structured(WaterConfig())
    torch.manual_seed(1)
    floored = oracle.OracleInversion(1.0, every_term, floor=0.1)(clean)
    torch.manual_seed(1)
    exact = oracle.OracleInversion(1.0, every_term, floor=0.0)(clean)
    assert not torch.allclose(floored, exact), "the floor bounds the noise's amplification where the water took most"


def test_the_oracle_inversion_study_sets_each_oracle_beside_u_vio_on_the_same_windows(tiny_dataset, tmp_path):
    out = tmp_path / "oracle"
    environment = {**os.environ, "PATH": f"{BIN}{os.pathsep}{os.environ['PATH']}"}
    result = subprocess.run([str(BIN / "python"), str(REPO / "experiments/dehazing_effect/oracle_inversion.py"), str(out),
                             f"data.root={tiny_dataset[0]}", f"data.cache_dir={tmp_path / 'cache'}", "data.test_sequences=[7]",
                             "data.num_workers=0", "severity=1.0"],
                            cwd=tmp_path, env=environment, capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stderr[-3000:]
    table = (out / "oracle_inversion.md").read_text()
    assert table.strip() in result.stdout
    rows = [line.strip("| ").split(" | ") for line in table.splitlines()[2:]]
    assert [row[:2] for row in rows] == [["1", "h07"]]
    errors = {name: sum(m["model"]["trans_rmse_m"]) / 3 for name, m in load_metrics(out / "0" / "metrics.json")[1]["h07"].items()}
    cells = [f"{errors['turbid']:.4f}"]
    for name in _oracle_inversion().ORACLES:
        cells += [f"{errors[name]:.4f}", f"{errors[name] / errors['turbid']:.3f}"]
    assert rows[0][2:] == cells
    assert len(set(errors.values())) == 1 + len(_oracle_inversion().ORACLES), "the inversions change what the release reads"


def test_the_snow_opening_removes_flakes_smaller_than_its_footprint_and_keeps_larger_bright_shapes(monkeypatch):
    import torch

    study = _dehazing_study("snow_opening", monkeypatch)
    video = torch.full((1, 2, 1, 24, 32), 0.3)
    video[..., 5, 7] = 0.9  # a one-pixel flake
    video[..., 12:20, 16:26] = 0.8  # a bright stone, wider than the footprint
    opened = study.Opening(3)(video)
    assert opened[..., 5, 7].eq(0.3).all(), "the flake is gone"
    assert torch.equal(opened[..., 12:20, 16:26], video[..., 12:20, 16:26]) and opened[..., 0, 0].eq(0.3).all()
    study.register()
    from duvio.scenarios import build_scenario

    torch.manual_seed(0)
    raw = build_scenario("turbid", 1.0)(video)
    torch.manual_seed(0)
    assert torch.equal(build_scenario("turbid_opened3", 1.0)(video), study.Opening(3)(raw)), "the turbid frames, then the opening"


def test_the_flake_layer_study_scores_no_flake_found_as_zero_and_flakes_where_there_are_none_below(tiny_dataset, tmp_path):
    import importlib.util

    import torch

    from duvio.models.dehazer import DehazeGenerator

    spec = importlib.util.spec_from_file_location("flake_layer", REPO / "experiments/dehazing_effect/flake_layer.py")
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    module = study.test_frames({"root": str(tiny_dataset[0]), "cache_dir": str(tmp_path / "cache"), "image_size": [64, 48],
                                "test_sequences": [1, 7]}, every=20)
    generator = DehazeGenerator("mobilenet_v2", decoder_channels=[16, 8, 8, 8, 8], output="affine_snow").eval()
    none_found = study.explained(generator, module, 1.0)
    assert none_found["explained"] == pytest.approx(0.0, abs=1e-6) and none_found["snow_rms"] > 0
    with_noise = study.explained(generator, module, 1.0, noise=True)
    assert with_noise["explained"] == pytest.approx(0.0, abs=1e-6) and with_noise["snow_rms"] > none_found["snow_rms"], "noise on top"
    with torch.no_grad():
        generator.head.bias[3] = 0.05  # flakes everywhere
    assert study.explained(generator, module, 1.0)["explained"] < 0


def test_the_head_parts_take_out_what_they_name_from_turbids_own_frames(monkeypatch, tmp_path):
    import torch
    from omegaconf import OmegaConf

    from duvio.config import WaterConfig
    from duvio.data.transforms import resize_frames
    from duvio.models.dehazer import build_dehazer
    from duvio.scenarios import RandomTurbidWater, build_scenario, draws_name

    study = _dehazing_study("head_parts", monkeypatch)
    spec = {"name": "generator", "backbone": "mobilenet_v2", "decoder_channels": [16, 8, 8, 8, 8], "output": "affine_snow",
            "frames": {"image_size": [32, 24]}}
    generator = build_dehazer(spec).eval()
    with torch.no_grad():
        generator.head.bias[3] = 0.05  # a flake layer of 0.05 everywhere; no gain, offset or noise
    clean = 0.1 + 0.8 * torch.rand(2, 3, 1, 48, 64)
    water = OmegaConf.structured(WaterConfig())

    def part(removal: str, inverted: bool = False, on=water, size=None):
        torch.manual_seed(0)
        return study.HeadPart(1.0, on, generator, removal, inverted, size)(clean)

    torch.manual_seed(0)
    frames, share = RandomTurbidWater(1.0, water).with_snow_share(clean)
    assert torch.equal(part("head_without_flakes"), frames), "without its flakes this head is the identity, on turbid's frames"
    assert torch.equal(part("flakes"), (frames - 0.05).clamp(0, 1)) and torch.equal(part("head"), part("flakes"))
    assert share.max() > 0.05 and torch.equal(part("snow"), (frames - share).clamp(0, 1))
    quiet = OmegaConf.merge(water, {"read_std": 0.0, "shot_std": 0.0})
    assert torch.allclose(part("snow_noise"), part("snow", on=quiet), atol=1e-6), "no snow and no noise, the same medium"
    assert not torch.allclose(part("snow_noise"), part("snow"), atol=1e-3)
    mid = (part("snow") > 0.05) & (part("snow") < 0.95) & (part("snow_noise") > 0.05) & (part("snow_noise") < 0.95)
    assert torch.allclose(part("snow_denoised_4")[mid], ((part("snow") + part("snow_noise")) / 2)[mid], atol=1e-5), "half the noise"
    left = (part("snow_denoised_2") - part("snow_noise"))[mid].std() / (part("snow") - part("snow_noise"))[mid].std()
    assert float(left) == pytest.approx(2**-0.5, rel=1e-3), "two aligned frames: the noise over sqrt(2)"
    assert torch.equal(part("head_without_flakes", size=(32, 24)), resize_frames(frames, (32, 24))), "at the network's size"
    snowy_medium = OmegaConf.merge(water, {"read_std": 0.0, "shot_std": 0.0, "forward_scatter": [0.0, 0.0]})
    torch.manual_seed(0)
    turbid = RandomTurbidWater(1.0, snowy_medium)
    transmission = turbid.medium(clean, turbid.draw(clean))[0].view(clean.shape)
    clear = transmission > 0.05
    assert torch.allclose(part("snow", True, snowy_medium)[clear], clean[clear], atol=1e-4), "no snow, no noise: the scene"
    assert not torch.allclose(part("flakes", True, snowy_medium)[clear], clean[clear], atol=1e-2), "flakes that are not the snow"
    with pytest.raises(ValueError, match="affine_snow"):
        study.HeadPart(1.0, water, build_dehazer({**spec, "output": "affine_residual"}), "flakes", False)
    save_dehazer(tmp_path / "snow.pt", spec, generator)
    study.register(tmp_path / "snow.pt")
    scenarios = {name: build_scenario(name, 1.0) for name in study.PARTS}
    assert {draws_name(s, name) for name, s in scenarios.items()} == {"turbid"}, "each part sees turbid's windows"
    assert scenarios["turbid_flakes_out"](clean).shape == (2, 3, 1, 24, 32), "at the size the dehazer file records"
    study.register(tmp_path / "snow.pt", "degradation")
    assert build_scenario("turbid_flakes_out", 1.0)(clean).shape == clean.shape
    study.register(None, parts=["turbid_snow_out", "turbid_snow_out_denoised_2"])
    assert build_scenario("turbid_snow_out_denoised_2", 1.0)(clean).shape == (2, 3, 1, 96, 128), "the drawn parts: at the release's size"
    with pytest.raises(ValueError, match=r"the parts \['turbid_flakes_out'\] are a dehazer's"):
        study.register(None, parts=["turbid_snow_out", "turbid_flakes_out"])
