"""duvio-train-dehazer, duvio-eval-dehazer and DU-VIO training end to end on the tiny dataset."""

from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from duvio.data.natural import NATIVE_FRAME_SIZE, NATURAL_TEST, NaturalFrames
from duvio.data.transforms import degradation_size, to_network_input
from duvio.evaluation.metrics_file import load_metrics
from duvio.models.dehazer import read_dehazer
from tests.conftest import hparams_tab, run_cli

IMAGE_METRICS = {"psnr", "psnr_pooled", "ssim", "mse", "rmse", "pair_corr", "latency_ms"}




def _data(root: Path, cache: Path) -> list[str]:
    return [
        f"data.root={root}", f"data.cache_dir={cache}", "data.train_sequences=[1]", "data.val_sequences=[7]",
        "data.test_sequences=[7]", "data.image_size=[64,32]", "data.cache_size=[64,32]", "data.num_workers=0",
        "data.batch_size=8",
    ]


@pytest.fixture(scope="module")
def dehazer_run(tiny_dataset, tmp_path_factory) -> Path:
    root, _ = tiny_dataset
    run = tmp_path_factory.mktemp("dehazer")
    run_cli("duvio-train-dehazer", "experiment=dehazer_quickstart", "dehazer/backbone=mobilenet_v2",
         "dehazer.decoder_channels=[32,16,16,8,8]", "dehazer.disc_width=8", "gap_frames=2", "trainer.max_epochs=1",
         "natural_share=0.2", "trainer.enable_progress_bar=false", *_data(root, run / "cache"), f"hydra.run.dir={run}", cwd=run)
    return run


def test_train_dehazer_leaves_checkpoints_and_a_dehazer_file(dehazer_run):
    assert (dehazer_run / "checkpoints" / "last.ckpt").is_file()
    spec, state = read_dehazer(dehazer_run / "dehazer.pt")
    assert spec["name"] == "generator" and spec["backbone"] == "mobilenet_v2"
    spec_from_ckpt, state_from_ckpt = read_dehazer(dehazer_run / "checkpoints" / "last.ckpt")
    assert spec_from_ckpt == spec and state_from_ckpt.keys() == state.keys()
    settings, columns = hparams_tab(dehazer_run / "tensorboard")
    assert settings["backbone"] == "mobilenet_v2" and settings["output"] == "affine"
    assert settings["scenarios"] == "original,distortion,turbid" and settings["max_epochs"] == 1
    assert settings["natural_share"] == pytest.approx(0.2)
    assert {"val/l1", "val/harm_db", "val/turbid/psnr", "val/original/ssim"} <= columns


def test_eval_dehazer_writes_metrics_for_every_method(dehazer_run, tiny_dataset, tmp_path):
    out = tmp_path / "eval"
    run_cli("duvio-eval-dehazer", f"ckpt_path={dehazer_run / 'dehazer.pt'}", *_data(tiny_dataset[0], tmp_path / "cache"),
         "scenarios=[distortion,turbid]", f"hydra.run.dir={out}", cwd=tmp_path)
    metrics = load_metrics(out / "metrics.json")[1]
    assert set(metrics) == {"distortion", "turbid"}
    for by_method in metrics.values():
        assert set(by_method) == {"model", "identity", "clahe", "dark_channel_prior"}
        assert all(set(values) == IMAGE_METRICS for values in by_method.values())
        assert all(-1.0 <= values["pair_corr"] <= 1.0 for values in by_method.values())
    assert metrics["turbid"]["identity"]["pair_corr"] < 0.99, "turbid frames do not keep the clean change"
    # A grid of restored frames per scenario: rows of model | identity (the degraded frame) | clahe | dark channel | clean
    grid = cv2.imread(str(out / "frames" / "turbid.png"), cv2.IMREAD_GRAYSCALE)
    assert grid.shape == (4 * 34 + 2, 5 * 64 + 4)  # 64 x 32 frames, rows 2 px apart
    cells = [[grid[2 + 34 * r : 34 * (r + 1), 2 + 64 * c : 2 + 64 * (c + 1)].astype(float) for c in range(5)] for r in range(4)]
    degraded, clean = np.stack([row[1] for row in cells]), np.stack([row[4] for row in cells])
    identity_psnr = 10 * np.log10(255**2 / np.mean((degraded - clean) ** 2, axis=(1, 2)))
    # The grid holds the evaluated frames: its 8-bit identity and clean columns give the identity's PSNR of those frames
    assert metrics["turbid"]["identity"]["psnr"] < 40 and abs(identity_psnr.mean() - metrics["turbid"]["identity"]["psnr"]) < 3
    assert not np.array_equal(cells[0][0], cells[0][1]) and not np.array_equal(cells[0][1], cells[0][4])


def test_eval_dehazer_tests_on_held_out_natural_photographs_when_asked(dehazer_run, tiny_dataset, tmp_path):
    from duvio.evaluation.runs import evaluate_dehazer_file
    from duvio.config import compose_command

    def evaluate(*overrides: str) -> dict:
        cfg = compose_command("eval_dehazer", [f"ckpt_path={dehazer_run / 'dehazer.pt'}", *_data(tiny_dataset[0], tmp_path / "cache"),
                                              "scenarios=[original,turbid]", "severity=1.0", *overrides])
        return evaluate_dehazer_file(cfg, tmp_path / "_".join(overrides or ("sequences",)))

    natural = evaluate("images=natural")
    assert natural["turbid"]["identity"]["psnr"] < 30 < natural["original"]["identity"]["psnr"]
    assert all(set(values) == IMAGE_METRICS for values in natural["turbid"].values())
    grid = cv2.imread(str(tmp_path / "images=natural" / "frames" / "turbid.png"), cv2.IMREAD_GRAYSCALE)
    # the first row's clean frame: the first held-out crop, kept at the degradation size as a sequence's frames are
    clean = grid[2:34, 2 + 4 * 64 : 2 + 5 * 64].astype(float)
    kept = NaturalFrames(NATURAL_TEST, degradation_size((64, 32), NATIVE_FRAME_SIZE), 1)[0]["frame"]
    expected = to_network_input(kept[None], (64, 32))[0, 0].numpy() * 255
    assert np.abs(clean - expected).max() <= 1.0
    with pytest.raises(ValueError, match="images='photos' is out of range"):
        evaluate("images=photos")


def test_duvio_trains_with_the_dehazer_in_front(dehazer_run, tiny_dataset, tmp_path):
    run_cli("duvio-train", "experiment=quickstart", f"dehazer.checkpoint={dehazer_run / 'dehazer.pt'}", "trainer.max_epochs=1",
         "data.seq_len=5", "trainer.enable_progress_bar=false", *_data(tiny_dataset[0], tmp_path / "cache"),
         f"hydra.run.dir={tmp_path / 'duvio'}", cwd=tmp_path)
    checkpoint = torch.load(tmp_path / "duvio" / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=False)
    assert checkpoint["hyper_parameters"]["dehazer"]["backbone"] == "mobilenet_v2"
    _, state = read_dehazer(dehazer_run / "dehazer.pt")
    key = next(iter(state))
    torch.testing.assert_close(checkpoint["state_dict"][f"dehazer.{key}"], state[key])  # frozen: unchanged
    settings, _ = hparams_tab(tmp_path / "duvio" / "tensorboard")
    assert settings["model"] == "DU-VIO" and settings["backbone"] == "mobilenet_v2" and settings["dehazer"] == dehazer_run.name


def test_the_identitys_scores_are_those_of_the_degraded_frames_and_another_size_is_said(dehazer_run, tiny_dataset, tmp_path, caplog):
    """An identity model scores exactly as the identity baseline, whose PSNR is the per-image mean of PSNR(degraded, clean)."""
    from omegaconf import OmegaConf

    from duvio.config import DataConfig
    from duvio.data.datamodule import DehazeDataModule
    from duvio.evaluation.images import evaluate_dehazer
    from duvio.evaluation.runs import evaluate_dehazer_file
    from duvio.models.dehazer import IdentityDehazer
    from duvio.config import compose_command

    data = OmegaConf.structured(DataConfig(root=str(tiny_dataset[0]), cache_dir=str(tmp_path / "cache"), test_sequences=[7],
                                           image_size=[64, 32], cache_size=[64, 32], num_workers=0, batch_size=8))
    results = evaluate_dehazer(IdentityDehazer(), data, ["turbid"], tmp_path / "identity", progress=False)["turbid"]
    drop = {"latency_ms"}
    assert {k: v for k, v in results["model"].items() if k not in drop} == {k: v for k, v in results["identity"].items() if k not in drop}
    module = DehazeDataModule(data, ["turbid"], test_every=5, progress=False, stages=("test",), next_frame=True)  # the evaluation's frames
    module.prepare_data()
    module.setup("test")
    psnrs = []
    for raw in module.test_dataloader():
        batch = module.prepare_batch(raw, "test")
        error = ((batch["degraded"].clamp(0, 1) - batch["clean"]) * 255).double() ** 2
        psnrs += (10 * torch.log10(255**2 / error.mean(dim=(1, 2, 3)))).tolist()
    assert len(psnrs) > 4 and results["identity"]["psnr"] == pytest.approx(np.mean(psnrs), rel=1e-5)
    with caplog.at_level("WARNING"):
        at_twice = evaluate_dehazer_file(compose_command("eval_dehazer", [
            f"ckpt_path={dehazer_run / 'dehazer.pt'}", *_data(tiny_dataset[0], tmp_path / "cache"), "scenarios=[turbid]",
            "image_size=[128,64]"]), tmp_path / "twice")
    assert "evaluating at [128, 64] instead of the size" in caplog.text
    grid = cv2.imread(str(tmp_path / "twice" / "frames" / "turbid.png"), cv2.IMREAD_GRAYSCALE)
    assert grid.shape[1] == 5 * 128 + 4 and at_twice["turbid"]["identity"]["psnr"] != pytest.approx(results["identity"]["psnr"])


def test_the_dehazer_kept_is_the_one_a_clean_trained_pose_network_does_best_behind(tiny_dataset, tmp_path):
    """``monitor=val/zero_shot_trans_ratio`` over ``zero_shot.severities``: logged after each validation, it is
    what duvio-eval measures with the kept dehazer.pt in front of the same pose network and without it,
    under the same waters and seed: per severity the error over the raw frames', then the mean."""
    from omegaconf import OmegaConf
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    from duvio.evaluation.runs import evaluate_checkpoint
    from duvio.training.runs import train_dehazer
    from tests.conftest import RELEASE as pose  # a network that reads the frames, so the severities differ
    from duvio.config import compose_command

    root = tiny_dataset[0]
    dehazer = ["experiment=dehazer_quickstart", "dehazer/backbone=mobilenet_v2", "dehazer.decoder_channels=[32,16,16,8,8]",
               "dehazer.disc_width=8", "gap_frames=2", "trainer.max_epochs=1", "trainer.limit_train_batches=2",
               "trainer.enable_progress_bar=false", "trainer.precision=32-true", "severity=1.0", "seed=3",  # duvio-eval's fp32
               *_data(root, tmp_path / "cache"), "data.image_size=[128,96]", "data.cache_size=[128,96]"]
    cfg = compose_command("train_dehazer", [*dehazer, f"zero_shot.checkpoint={pose}", "zero_shot.severities=[1.0,0.4]",
                                           "monitor=val/zero_shot_trans_ratio"])
    logged = train_dehazer(cfg, tmp_path / "dehazer")
    (kept,) = (tmp_path / "dehazer" / "checkpoints").glob("epoch*-val_zero_shot_trans_ratio*.ckpt")
    assert f"{logged:.5f}" in kept.name

    def measured(severity: float, *dehazed: str) -> float:
        evaluation = compose_command("eval", [f"ckpt_path={pose}", *dehazed, f"data.root={root}", f"data.cache_dir={tmp_path / 'cache'}",
                                             "data.test_sequences=[7]", "scenarios=[turbid]", f"severity={severity}", "seed=3",
                                             "progress=false"])
        return float(np.mean(evaluate_checkpoint(evaluation, tmp_path / "eval")["h07"]["turbid"]["model"]["trans_rmse_m"]))

    behind = f"dehazer_checkpoint={tmp_path / 'dehazer' / 'dehazer.pt'}"
    dehazed, raw = {s: measured(s, behind) for s in (1.0, 0.4)}, {s: measured(s) for s in (1.0, 0.4)}
    assert dehazed[1.0] != pytest.approx(dehazed[0.4], rel=1e-3)
    assert logged == pytest.approx(np.mean([dehazed[s] / raw[s] for s in (1.0, 0.4)]), rel=1e-4)
    events = EventAccumulator(str(tmp_path / "dehazer" / "tensorboard"))
    events.Reload()
    scalars = {tag: events.Scalars(tag)[-1].value for tag in events.Tags()["scalars"] if tag.startswith("val/zero_shot")}
    assert scalars["val/zero_shot_trans_ratio/severity_0.4"] == pytest.approx(dehazed[0.4] / raw[0.4], rel=1e-4)
    assert scalars["val/zero_shot_trans_rmse_m"] == pytest.approx(np.mean(list(dehazed.values())), rel=1e-4)
    with pytest.raises(ValueError, match="monitor"):
        train_dehazer(compose_command("train_dehazer", [*dehazer, "monitor=val/zero_shot_ate_m"]), tmp_path / "refused")
    with pytest.raises(ValueError, match=r"zero_shot.severities=\[1.5\] is out of range"):
        train_dehazer(OmegaConf.merge(cfg, {"zero_shot": {"severities": [1.5]}}), tmp_path / "refused")
    smaller = OmegaConf.merge(cfg, {"data": {"image_size": [64, 32], "cache_size": [64, 32]}})
    with pytest.raises(ValueError, match=r"zero_shot.checkpoint=.*\[128, 96\] frames"):
        train_dehazer(smaller, tmp_path / "refused")
    assert not (tmp_path / "refused").exists()


def test_an_end_to_end_dehazer_is_trained_with_the_pose_network_and_kept_in_its_checkpoint(dehazer_run, tiny_dataset, tmp_path):
    from duvio.data.datamodule import PoseDataModule
    from duvio.training.runs import train_pose
    from duvio.config import compose_command

    cfg = compose_command("train", ["experiment=quickstart", f"dehazer.checkpoint={dehazer_run / 'dehazer.pt'}", "dehazer.trainable=true",
                                   "dehazer.lr=1e-3", "scenario=turbid", "trainer.max_epochs=1", "trainer.limit_train_batches=2",
                                   "data.seq_len=5", "trainer.enable_progress_bar=false", *_data(tiny_dataset[0], tmp_path / "cache")])
    train_pose(cfg, tmp_path / "e2e")
    checkpoint = torch.load(tmp_path / "e2e" / "checkpoints" / "last.ckpt", map_location="cpu", weights_only=False)
    _, state = read_dehazer(dehazer_run / "dehazer.pt")
    assert any(not torch.equal(checkpoint["state_dict"][f"dehazer.{k}"], v) for k, v in state.items() if v.is_floating_point())
    assert checkpoint["hyper_parameters"]["dehazer_training"]["lr"] == pytest.approx(1e-3)
    module = PoseDataModule(cfg.data, cfg.scenario, progress=False, keep_clean=True)
    module.setup("fit")
    batch = module.prepare_batch(next(iter(module.train_dataloader())), "train")
    assert batch["clean_frames"].shape == batch["frames"].shape and (batch["clean_frames"] - batch["frames"]).abs().mean() > 0.01
