"""Every preset of conf/ composes against its schema and runs (fast_dev_run on the tiny dataset)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import torch
from lightning.pytorch import Callback
from omegaconf import OmegaConf

from duvio.config import CONF_DIR, check_train_dehazer, compose_command
from duvio.data.datamodule import PoseDataModule
from duvio.models.vio import DUVIONet
from duvio.models.dehazer import IdentityDehazer, save_dehazer
from duvio.models.derotation import HARBOR_CAMERA
from duvio.tasks.pose import PoseTask
from duvio.training.runs import train_dehazer
from duvio.training.runs import train_pose as train
from tests.conftest import RELEASE, run_cli

POSE_PRESETS = ["quickstart", "motion", "robust_motion", "paper_uvio", "paper_duvio"]
DEHAZER_PRESETS = ["dehazer_quickstart", "dehazer_paper", "dehazer_odometry", "dehazer_pose_features", "dehazer_snow", "dehazer_flakes",
                   "dehazer_flakes_noise"]


def _experiments() -> set[str]:
    return {p.stem for p in (Path(CONF_DIR) / "experiment").glob("*.yaml")}


def _tiny(root: Path, tmp_path: Path) -> list[str]:
    """The tiny dataset, one-window batches of three frames; everything else as the preset says."""
    return [
        f"data.root={root}", f"data.cache_dir={tmp_path / 'cache'}", "data.train_sequences=[1]", "data.val_sequences=[7]",
        "data.test_sequences=[7]", "data.num_workers=0", "data.batch_size=2", "data.seq_len=3", "debug=fast_dev_run",
        "trainer.enable_progress_bar=false",
    ]


def test_every_experiment_file_is_covered_here():
    assert _experiments() == set(POSE_PRESETS) | set(DEHAZER_PRESETS)


@pytest.mark.parametrize(("command", "preset"), [("train", p) for p in POSE_PRESETS] + [("train_dehazer", p) for p in DEHAZER_PRESETS])
def test_no_preset_pins_the_precision(command, preset):
    """``auto`` decides per machine: bf16 is emulated, about 7x slower than fp32, on AVX2-only CPUs."""
    for overrides in ([f"experiment={preset}"], [f"experiment={preset}", "trainer=ddp"]):
        assert compose_command(command, overrides).trainer.precision == "auto"


class StepWitness(Callback):
    """Records, per fit, which of the module's children a training step changed and their sizes."""

    fits: list[dict] = []

    def on_train_start(self, trainer, pl_module) -> None:
        self.before = {k: v.detach().clone() for k, v in pl_module.named_parameters()}

    def on_train_end(self, trainer, pl_module) -> None:
        changed = {k.split(".")[0] for k, v in pl_module.named_parameters() if not torch.equal(v, self.before[k])}
        sizes = {name: sum(p.numel() for p in child.parameters()) for name, child in pl_module.named_children()}
        camera = getattr(getattr(pl_module, "net", None), "camera", None)  # a derotating pose network's
        StepWitness.fits.append({"changed": changed, "sizes": sizes, "steps": trainer.global_step, "camera": camera})


WITNESS = "+callbacks.witness._target_=tests.test_presets.StepWitness"


@pytest.mark.parametrize("preset", POSE_PRESETS)
def test_pose_preset_trains_its_own_network_for_one_step(preset, tiny_dataset, tmp_path):
    overrides = [f"experiment={preset}", *_tiny(tiny_dataset[0], tmp_path), WITNESS]
    if preset == "paper_duvio":
        save_dehazer(tmp_path / "identity.pt", {"name": "identity"}, IdentityDehazer())
        overrides.append(f"dehazer.checkpoint={tmp_path / 'identity.pt'}")
    cfg = compose_command("train", overrides)
    assert cfg.trainer.fast_dev_run and not cfg.resume
    StepWitness.fits.clear()
    train(cfg, tmp_path / "run")  # fast_dev_run: no checkpoint, so no best value to return
    (fit,) = StepWitness.fits
    assert fit["steps"] == 1 and fit["changed"] == {"net"}  # the dehazer in front (if any) stays frozen
    assert fit["sizes"]["net"] == sum(p.numel() for p in DUVIONet(cfg.model, tuple(cfg.data.image_size)).parameters())
    if cfg.model.derotate:  # the training data's camera, kept with the weights
        assert fit["camera"].tolist() == pytest.approx(HARBOR_CAMERA)
    else:
        assert fit["camera"] is None
    written = OmegaConf.load(tmp_path / "run" / "config.yaml")
    assert written.model == OmegaConf.to_container(cfg.model, resolve=True)


@pytest.mark.parametrize("preset", DEHAZER_PRESETS)
def test_dehazer_preset_trains_both_networks_for_one_step(preset, tiny_dataset, tmp_path):
    from duvio.tasks.dehaze import DehazeGAN

    overrides = [f"experiment={preset}", *_tiny(tiny_dataset[0], tmp_path), "gap_frames=2", WITNESS]
    if preset in ("dehazer_pose_features", "dehazer_snow", "dehazer_flakes", "dehazer_flakes_noise"):  # trained for the release's encoder
        overrides.append(f"zero_shot.checkpoint={RELEASE}")
    cfg = compose_command("train_dehazer", overrides)
    StepWitness.fits.clear()
    train_dehazer(cfg, tmp_path / "run")
    (fit,) = StepWitness.fits
    assert fit["changed"] == {"generator", "discriminator"} and fit["steps"] == 2  # one step of each optimiser, the pose encoder frozen
    assert fit["sizes"]["generator"] == sum(p.numel() for p in DehazeGAN.from_config(cfg).generator.parameters())
    written = OmegaConf.load(tmp_path / "run" / "config.yaml")
    assert written.dehazer == OmegaConf.to_container(cfg.dehazer, resolve=True)


def test_paper_presets_hold_the_papers_values():
    uvio = compose_command("train", ["experiment=paper_uvio"])
    assert list(uvio.data.image_size) == [512, 256] and uvio.model.imu_window == 11
    assert uvio.data.batch_size == 16 and uvio.optim.lr == pytest.approx(1e-6) and list(uvio.optim.betas) == [0.9, 0.999]
    assert uvio.trainer.max_epochs == 20 and uvio.optim.alpha == 100.0 and not uvio.model.gyro_prior
    assert list(uvio.model.encoder_channels) == [64, 128, 256, 256, 512, 512, 512, 512, 1024]
    assert uvio.model.lstm_hidden == 1024 and uvio.model.visual_dim == 512 and uvio.model.inertial_dim == 256
    assert [list(uvio.data[f"{s}_sequences"]) for s in ("train", "val", "test")] == [[2, 4, 6], [3, 5], [1, 7]]
    assert compose_command("train", ["experiment=paper_duvio"]).require_dehazer
    dehazer = compose_command("train_dehazer", ["experiment=dehazer_paper"])
    assert dehazer.trainer.max_epochs == 50 and dehazer.train_fraction == 0.8 and dehazer.dehazer.backbone.name == "densenet121"
    assert uvio.model.fusion == "concat", "the paper concatenates"
    assert not uvio.model.derotate, "the paper's encoder sees the frames as recorded"
    odometry = compose_command("train_dehazer", ["experiment=dehazer_odometry"])
    frames = torch.load(RELEASE, map_location="cpu", weights_only=False)["hyper_parameters"]["frames"]
    assert list(odometry.data.image_size) == frames["image_size"], "the odometry dehazer is made for the release's frames"
    assert odometry.dehazer.output == "affine_residual" and odometry.dehazer.temporal_weight > 0
    assert list(odometry.severity_range) == [0.0, 1.0]
    for_pose = compose_command("train_dehazer", ["experiment=dehazer_pose_features", f"zero_shot.checkpoint={RELEASE}"])
    check_train_dehazer(for_pose)
    assert for_pose.dehazer.pose_feature_weight > 0 and for_pose.monitor == "val/zero_shot_trans_rmse_m"
    assert for_pose.dehazer.temporal_weight == odometry.dehazer.temporal_weight and list(for_pose.data.image_size) == frames["image_size"]
    snow = compose_command("train_dehazer", ["experiment=dehazer_snow", f"zero_shot.checkpoint={RELEASE}"])
    check_train_dehazer(snow)
    assert snow.dehazer.output == "affine_snow" and snow.dehazer.snow_weight > 0
    assert snow.dehazer.pose_feature_weight == for_pose.dehazer.pose_feature_weight and snow.monitor == for_pose.monitor
    flakes = compose_command("train_dehazer", ["experiment=dehazer_flakes", f"zero_shot.checkpoint={RELEASE}"])
    check_train_dehazer(flakes)
    terms = ("l1_weight", "log_mse_weight", "adversarial_weight", "temporal_weight", "pose_feature_weight", "pose_read_weight")
    assert flakes.dehazer.output == "flakes" and flakes.dehazer.snow_weight > 0 and not any(flakes.dehazer[t] for t in terms)
    assert flakes.monitor == for_pose.monitor and flakes.natural_share == for_pose.natural_share
    denoiser = compose_command("train_dehazer", ["experiment=dehazer_flakes_noise", f"zero_shot.checkpoint={RELEASE}"])
    check_train_dehazer(denoiser)
    assert denoiser.dehazer.snow_noise and not flakes.dehazer.snow_noise
    assert OmegaConf.merge(denoiser.dehazer, {"snow_noise": False}) == flakes.dehazer, "the flakes recipe, the noise in its target"


def test_the_robust_recipe_tests_each_smooth_family_on_a_sequence_it_never_trained_on():
    from duvio.synth.trajectory import SMOOTH_FAMILIES, motion_character

    motion, robust = (compose_command("train", [f"experiment={p}"]) for p in ("motion", "robust_motion"))
    train, test = set(robust.data.train_sequences), set(robust.data.test_sequences)
    assert not train & test and len(train) == len(motion.data.train_sequences)  # as many windows as the release's recipe
    assert {motion_character(n) for n in test if n > 10} == set(SMOOTH_FAMILIES) == {motion_character(n) for n in train if n > 22}
    assert {1, 7, 8, 9, 10} <= test and robust.model.fusion == "soft" and robust.data.imu_augmentation > 0
    assert robust.optim.vision_anchor == 0 < motion.optim.vision_anchor  # the robust recipe as it was measured
    assert list(robust.data.image_size) == list(motion.data.image_size) and robust.trainer.max_epochs == motion.trainer.max_epochs


def test_derived_values_follow_their_source():
    cfg = compose_command("train", ["experiment=quickstart", "data.image_size=[96,48]"])
    assert list(cfg.data.cache_size) == [96, 48]
    assert PoseTask.from_config(cfg).net.visual.image_size == (96, 48)  # the network's size is the data's, recorded once


@pytest.mark.parametrize("name", ["synthetic", "aqualoc"])
def test_data_presets_compose_with_the_schema(name):
    data = compose_command("train", [f"data={name}"]).data
    assert [list(data[f"{s}_sequences"]) for s in ("train", "val", "test")] == [[2, 4, 6], [3, 5], [1, 7]]
    if name == "aqualoc":
        assert OmegaConf.is_missing(data, "root")  # the real download's path must be given
        assert data.fraction == pytest.approx(1 / 3) and data.generate is False
    else:
        assert data.root.endswith("synthetic") and data.fraction == 1.0
    with pytest.raises(Exception, match="trian_sequences"):
        compose_command("train", [f"data={name}", "data.trian_sequences=[1]"])


@pytest.mark.parametrize(("logger", "names"), [("tensorboard", {"tensorboard"}), ("csv", {"csv"}), ("many", {"tensorboard", "csv"}), ("none", set())])
def test_logger_presets(logger, names):
    assert set(compose_command("train", [f"logger={logger}"]).logger) == names


def test_ddp_preset_trains_with_two_processes_each_taking_its_share(tiny_dataset, tmp_path):
    trainer = compose_command("train", ["trainer=ddp"]).trainer
    assert trainer.strategy == "ddp" and trainer.accelerator == "gpu" and trainer.precision == "auto"
    # The same strategy on two CPU processes (gloo), as a user runs it: each rank takes half the windows.
    data = [o for o in _tiny(tiny_dataset[0], tmp_path) if o.startswith("data.")] + ["data.image_size=[64,32]"]
    ddp = ["trainer=ddp", "trainer.accelerator=cpu", "trainer.devices=2", "trainer.precision=32-true", "trainer.max_epochs=1",
           "trainer.enable_progress_bar=false", f"hydra.run.dir={tmp_path / 'run'}"]
    run_cli("duvio-train", "experiment=quickstart", *data, *ddp, cwd=tmp_path)
    checkpoint = torch.load(tmp_path / "run" / "checkpoints" / "last.ckpt", weights_only=True)
    cfg = compose_command("train", ["experiment=quickstart", *data])
    module = PoseDataModule(cfg.data, cfg.scenario, progress=False, splits=("train",))
    module.setup("fit")
    windows = len(module.datasets["train"])
    assert checkpoint["global_step"] == math.ceil(math.ceil(windows / 2) / cfg.data.batch_size)


RANK_SCRIPT = '''
import sys

import lightning as L
import torch
from hydra import compose, initialize_config_dir

from duvio.tasks.pose import PoseTask
from duvio.config import CONF_DIR
from duvio.data.aqualoc import HARBOR_CALIBRATION
from duvio.data.datamodule import PoseDataModule
from duvio.models.vio import DUVIONet

out, overrides = sys.argv[1], sys.argv[2:]
with initialize_config_dir(config_dir=CONF_DIR, version_base="1.3"):
    cfg = compose(config_name="train", overrides=overrides)
L.seed_everything(0)
task = PoseTask.from_config(cfg)
torch.save(dict(task.net.named_parameters()), f"{out}/initial.pt")
trainer = L.Trainer(strategy="ddp", accelerator="cpu", devices=2, max_steps=3, limit_val_batches=0, logger=False,
                    enable_checkpointing=False, enable_progress_bar=False, enable_model_summary=False)
trainer.fit(task, PoseDataModule(cfg.data, cfg.scenario, progress=False))
torch.save(dict(task.net.named_parameters()), f"{out}/rank{trainer.global_rank}.pt")
'''


def test_ddp_ranks_hold_the_same_weights_after_training(tiny_dataset, tmp_path):
    """Two gloo processes, three steps: gradients are averaged, so both ranks end with the same weights."""
    script = tmp_path / "train_ddp.py"
    script.write_text(RANK_SCRIPT)
    data = [o for o in _tiny(tiny_dataset[0], tmp_path) if o.startswith("data.")] + ["data.image_size=[64,32]"]
    run_cli("python", str(script), str(tmp_path), "experiment=quickstart", *data, cwd=tmp_path)
    initial, first, second = (torch.load(tmp_path / f"{name}.pt", weights_only=True) for name in ("initial", "rank0", "rank1"))
    assert first.keys() == second.keys() == initial.keys()
    for name in first:
        assert torch.equal(first[name], second[name]), name
    assert any(not torch.equal(first[name], initial[name]) for name in first)  # it trained


def _logged_run(logger: str, tiny_dataset, tmp_path: Path) -> tuple[Path, float]:
    """One small training with ``logger=<logger>``; the run dir and the validation loss it ended with."""
    overrides = ["experiment=quickstart", f"logger={logger}", "trainer.max_epochs=1", "trainer.limit_train_batches=2",
                 f"data.root={tiny_dataset[0]}", f"data.cache_dir={tmp_path / 'cache'}", "data.train_sequences=[1]",
                 "data.val_sequences=[7]", "data.test_sequences=[7]", "data.image_size=[64,32]", "data.cache_size=[64,32]",
                 "data.seq_len=5", "data.num_workers=0", "data.batch_size=4", "trainer.enable_progress_bar=false"]
    if logger == "wandb":
        overrides.append("logger.wandb.offline=true")
    best = train(compose_command("train", overrides), tmp_path / "run")
    return tmp_path / "run", best


def test_the_wandb_preset_logs_offline_into_the_run_dir(tiny_dataset, tmp_path, monkeypatch):
    import json

    pytest.importorskip("wandb")
    monkeypatch.setenv("WANDB_DIR", str(tmp_path))  # nothing outside the run dir but W&B's own settings
    monkeypatch.setenv("WANDB_SILENT", "true")
    run, best = _logged_run("wandb", tiny_dataset, tmp_path)
    (offline,) = (run / "wandb").glob("offline-run-*")
    (log,) = offline.glob("run-*.wandb")  # W&B's record log, what `wandb sync` uploads: keys and JSON values in the clear
    records = log.read_bytes()
    assert b"val/loss" in records and json.dumps(best).encode() in records  # the run was finished and holds the metric
    assert b"modality_dropout" in records  # and the hyperparameters


def test_the_mlflow_preset_logs_to_a_database_in_the_working_directory(tiny_dataset, tmp_path, monkeypatch):
    pytest.importorskip("mlflow")
    from mlflow.tracking import MlflowClient

    monkeypatch.delenv("MLFLOW_TRACKING_URI", raising=False)
    monkeypatch.chdir(tmp_path)  # the default store: mlflow.db in the working directory, shared by the runs started there
    _, best = _logged_run("mlflow", tiny_dataset, tmp_path)
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path / 'mlflow.db'}")
    (experiment,) = [e for e in client.search_experiments() if e.name == "duvio"]
    (logged,) = client.search_runs([experiment.experiment_id])
    assert [m.value for m in client.get_metric_history(logged.info.run_id, "val/loss")][-1] == pytest.approx(best, rel=1e-6)
    assert float(logged.data.params["lr"]) == pytest.approx(3e-4) and logged.data.params["model/lstm_layers"] == "2"
