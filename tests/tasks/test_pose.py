"""PoseTask: the loss, a training step, the frozen dehazer interface."""

import math

import lightning as L
import numpy as np
import pytest
import torch
from torch.utils.data import DataLoader

from duvio import geometry
from duvio.models.dehazer import (
    DEHAZERS,
    IdentityDehazer,
    load_dehazer,
    read_dehazer,
    save_dehazer,
)
from duvio.models.derotation import HARBOR_CAMERA
from duvio.tasks.pose import PoseTask, measured_pose_loss, pose_loss, vector_to_matrix
from tests.models.test_vio import SIZE, SMALL

FRAMES = {"image_size": list(SIZE), "cache_size": None}


def test_pose_loss_by_hand():
    prediction = torch.zeros(1, 2, 6)
    target = torch.zeros(1, 2, 6)
    target[0, 0, 0] = 0.1  # 0.01 m^2 in the first step
    target[0, 1, 4] = 0.02  # 0.0004 rad^2 in the second
    loss, translation, rotation = pose_loss(prediction, target, alpha=100.0)
    assert float(translation) == pytest.approx(0.005)
    assert float(rotation) == pytest.approx(0.0002)
    assert float(loss) == pytest.approx(0.005 + 100 * 0.0002)


def _batch():
    return {"frames": torch.rand(2, 4, 1, 32, 64), "imu": torch.randn(2, 3, 11, 6), "target": 0.01 * torch.randn(2, 3, 6)}


def test_training_step_gives_a_finite_loss_with_gradients():
    task = PoseTask(frames=FRAMES, model=SMALL, lr=1e-3)
    loss = task.training_step(_batch(), 0)
    loss.backward()
    assert torch.isfinite(loss)
    assert all(p.grad is not None for p in task.net.parameters() if p.requires_grad)


class _Scale(torch.nn.Module):
    def __init__(self, factor: float = 1.0):
        super().__init__()
        self.factor = torch.nn.Parameter(torch.tensor(factor))
        self.norm = torch.nn.BatchNorm2d(1)

    def forward(self, frames):
        return (frames * self.factor).clamp(0, 1)


def test_dehazer_file_round_trip_and_frozen_in_front(tmp_path, monkeypatch):
    monkeypatch.setitem(DEHAZERS, "scale", _Scale)
    save_dehazer(tmp_path / "dehazer.pt", {"name": "scale", "factor": 0.5}, _Scale(0.5))
    spec, module = load_dehazer(tmp_path / "dehazer.pt")
    assert spec == {"name": "scale", "factor": 0.5}
    assert not module.training and not any(p.requires_grad for p in module.parameters())
    task = PoseTask(frames=FRAMES, model=SMALL, dehazer=spec)
    task.dehazer.load_state_dict(module.state_dict())
    task.train()
    assert task.net.training and not task.dehazer.training
    frames = torch.rand(1, 3, 1, 32, 64)
    torch.testing.assert_close(task.dehaze(frames), (frames * 0.5).clamp(0, 1))
    task.training_step(_batch(), 0).backward()
    assert task.dehazer.factor.grad is None


def test_identity_dehazer_and_bad_files(tmp_path):
    save_dehazer(tmp_path / "identity.pt", {"name": "identity"}, IdentityDehazer())
    _, module = load_dehazer(tmp_path / "identity.pt")
    frames = torch.rand(2, 1, 8, 8)
    assert torch.equal(module(frames), frames)
    torch.save({"state_dict": {}}, tmp_path / "other.pt")
    with pytest.raises(ValueError, match="not a duvio dehazer file"):
        read_dehazer(tmp_path / "other.pt")
    with pytest.raises(FileNotFoundError):
        read_dehazer(tmp_path / "missing.pt")


def test_vector_to_matrix_follows_the_geometry_convention():
    vectors = np.random.default_rng(0).normal(0.0, 0.5, (7, 6))
    np.testing.assert_allclose(vector_to_matrix(torch.from_numpy(vectors)).numpy(), geometry.vector_to_pose(vectors), atol=1e-12)


def test_measured_loss_sees_only_the_motion_between_measured_frames():
    rng = np.random.default_rng(1)
    target = torch.from_numpy(rng.normal(0.0, 0.05, (1, 10, 6)))
    measured = torch.zeros(1, 11, dtype=torch.bool)
    measured[0, [2, 7]] = True
    assert float(measured_pose_loss(target, target, measured)[0]) == pytest.approx(0.0, abs=1e-20)
    # moving motion from pair 3 to pair 4 keeps the chain 2 -> 7 (for translations only, which commute)
    shifted = target.clone()
    shifted[..., 3:] = 0.0
    plain = shifted.clone()
    shifted[0, 3, :3] += 0.01
    shifted[0, 4, :3] -= 0.01
    assert float(measured_pose_loss(shifted, plain, measured)[0]) == pytest.approx(0.0, abs=1e-20)
    assert float(pose_loss(shifted, plain)[0]) > 0.0  # which the per-frame loss punishes
    off = plain.clone()
    off[0, 8, :3] += 0.5  # after the last measured frame: not seen
    assert float(measured_pose_loss(off, plain, measured)[0]) == pytest.approx(0.0, abs=1e-20)
    off[0, 5, 0] += 0.1
    loss, translation, _ = measured_pose_loss(off, plain, measured)
    assert float(translation) == pytest.approx(0.01) and float(loss) == pytest.approx(0.01)
    nothing = measured_pose_loss(off, plain, torch.zeros_like(measured))[0]
    assert float(nothing) == 0.0 and nothing.requires_grad is off.requires_grad


def test_init_from_takes_the_weights_but_not_the_optimiser(tmp_path, tiny_dataset):

    model = {**SMALL}
    source = PoseTask(frames=FRAMES, model=model)
    torch.save({"state_dict": source.state_dict(), "optimizer_states": [{"junk": 1}]}, tmp_path / "source.ckpt")
    task = PoseTask(frames=FRAMES, model=model)
    task.load_network_weights(tmp_path / "source.ckpt")
    for key, value in source.net.state_dict().items():
        torch.testing.assert_close(task.net.state_dict()[key], value)
    with pytest.raises(ValueError, match="does not match"):
        PoseTask(frames=FRAMES, model={**SMALL, "visual_dim": 8}).load_network_weights(tmp_path / "source.ckpt")
    with pytest.raises(FileNotFoundError, match="init_from"):
        task.load_network_weights(tmp_path / "missing.ckpt")


def test_a_released_checkpoint_keeps_weights_and_hyperparameters_only(tmp_path, capsys):
    from duvio.cli.release import main as release_main
    from duvio.training.release import release

    task = PoseTask(frames=FRAMES, model={**SMALL})
    full = {"state_dict": task.state_dict(), "hyper_parameters": dict(task.hparams), "optimizer_states": [{"a": 1}],
            "pytorch-lightning_version": "2.5.0", "epoch": 3, "global_step": 7}
    torch.save(full, tmp_path / "full.ckpt")
    assert release_main(["--ckpt", str(tmp_path / "full.ckpt"), "--out", str(tmp_path / "released.ckpt")]) == 0
    size = (tmp_path / "released.ckpt").stat().st_size / 2**20
    assert capsys.readouterr().out.strip() == f"wrote {tmp_path / 'released.ckpt'} ({size:.1f} MiB, epoch 3, step 7)"
    loaded = PoseTask.load_from_checkpoint(tmp_path / "released.ckpt", map_location="cpu")
    for key, value in task.state_dict().items():
        torch.testing.assert_close(loaded.state_dict()[key], value)
    assert "optimizer_states" not in torch.load(tmp_path / "released.ckpt", weights_only=True)
    with pytest.raises(ValueError, match="not a Lightning checkpoint"):
        torch.save({"weights": 1}, tmp_path / "other.ckpt")
        release(tmp_path / "other.ckpt", tmp_path / "x.ckpt")


def test_the_cosine_schedule_falls_per_step_from_lr_to_its_floor():
    torch.manual_seed(0)
    task = PoseTask(frames=FRAMES, model=SMALL, lr=1e-3, schedule="cosine", final_lr_ratio=0.1)
    seen: list[float] = []

    class Record(L.Callback):
        def on_train_batch_start(self, trainer, module, batch, batch_idx):
            seen.append(trainer.optimizers[0].param_groups[0]["lr"])

    trainer = L.Trainer(max_epochs=2, logger=False, enable_checkpointing=False, enable_progress_bar=False,
                        enable_model_summary=False, accelerator="cpu", callbacks=[Record()])
    trainer.fit(task, train_dataloaders=DataLoader([_batch() for _ in range(3)], batch_size=None))
    steps = 6  # 3 batches, 2 epochs
    expected = [1e-4 + (1e-3 - 1e-4) * (1 + math.cos(math.pi * k / steps)) / 2 for k in range(steps)]
    assert seen == pytest.approx(expected, rel=1e-9)
    assert trainer.optimizers[0].param_groups[0]["lr"] == pytest.approx(1e-4, rel=1e-9)
    with pytest.raises(ValueError, match="unknown schedule 'linear'"):
        PoseTask(frames=FRAMES, model=SMALL, schedule="linear")


def test_the_frame_size_is_the_datas_and_older_files_that_kept_it_in_the_model_still_load():
    task = PoseTask(frames={"image_size": [96, 64], "cache_size": [128, 96]}, model=SMALL)
    assert task.net.visual.image_size == (96, 64) and task.frames["cache_size"] == [128, 96]
    legacy = PoseTask(model={**SMALL, "image_size": [64, 32]})  # hyperparameters written before the size moved
    assert legacy.net.visual.image_size == (64, 32) and legacy.frames == {"image_size": [64, 32], "cache_size": None}


def _rotation_steps(*rotations) -> torch.Tensor:
    """(1, len, 6) pose vectors of pure rotations (scipy rotation objects), one per frame pair."""
    poses = np.stack([geometry.make_pose(r.as_matrix(), np.zeros(3)) for r in rotations])
    return torch.from_numpy(geometry.pose_to_vector(poses))[None]


def test_the_measured_losss_rotation_term_chains_non_commuting_steps_in_order():
    from scipy.spatial.transform import Rotation

    rx, ry, still = Rotation.from_euler("x", 0.4), Rotation.from_euler("y", 0.7), Rotation.identity()
    measured = torch.tensor([[True, False, True]])
    target = _rotation_steps(still, rx * ry)  # R_01 R_12 = Rx Ry over the measured interval 0 -> 2
    _, _, rotation = measured_pose_loss(_rotation_steps(rx, ry), target, measured)
    assert float(rotation) == pytest.approx(0.0, abs=1e-12)  # Rx then Ry chains to Rx Ry: nothing to learn
    _, _, rotation = measured_pose_loss(_rotation_steps(ry, rx), target, measured)
    by_hand = np.sum(((ry * rx).as_matrix() - (rx * ry).as_matrix()) ** 2) / 2  # |R_hat - R|_F^2 / 2
    assert by_hand > 0.01 and float(rotation) == pytest.approx(by_hand, rel=1e-9)


def test_a_measured_target_trains_on_the_measured_loss_and_validates_on_the_per_frame_one():
    task = PoseTask(model=SMALL, frames=FRAMES, target="measured", alpha=10.0)
    prediction = 0.01 * torch.randn(2, 3, 6, generator=torch.Generator().manual_seed(0))
    batch = {**_batch(), "measured": torch.tensor([[True, False, True, True], [True, True, False, True]])}
    task.net.forward = lambda *args, **kwargs: (prediction, None)
    measured = measured_pose_loss(prediction, batch["target"], batch["measured"], 10.0)[0]
    per_frame = pose_loss(prediction, batch["target"], 10.0)[0]
    assert float(measured) != pytest.approx(float(per_frame))
    assert float(task._step(batch, "train")) == pytest.approx(float(measured))
    assert float(task._step(batch, "val")) == pytest.approx(float(per_frame))


def _end_to_end(tmp_path, *overrides: str) -> PoseTask:
    from duvio.config import compose_command
    from tests.conftest import small_dehazer_file

    cfg = compose_command("train", ["experiment=quickstart", f"dehazer.checkpoint={small_dehazer_file(tmp_path / 'dehazer.pt', SIZE, brighten=True)}",
                                   f"data.image_size=[{SIZE[0]},{SIZE[1]}]", *overrides])
    task = PoseTask.from_config(cfg)
    task.net.set_camera(HARBOR_CAMERA)  # the quickstart derotates; duvio-train sets the camera at fit start
    return task


def test_an_end_to_end_dehazer_learns_through_the_pose_loss_in_its_own_learning_rate_group(tmp_path):
    torch.manual_seed(0)
    task = _end_to_end(tmp_path, "dehazer.trainable=true", "dehazer.lr=1e-5", "optim.schedule=constant")
    task.train()
    assert task.trains_dehazer and task.dehazer.training and all(p.requires_grad for p in task.dehazer.parameters())
    batch = {**_batch(), "gyro_rotation": torch.zeros(2, 3, 3)}  # the quickstart takes the gyro's rotation
    batch["clean_frames"] = batch["frames"].clamp(0.1, 0.9)
    task.training_step(batch, 0).backward()
    assert task.dehazer.head.weight.grad.abs().sum() > 0  # the pose loss and the anchor reach the dehazer
    groups = task.configure_optimizers().param_groups
    assert [g["lr"] for g in groups] == [pytest.approx(task.hparams.lr), pytest.approx(1e-5)]
    assert sum(len(g["params"]) for g in groups) == len(list(task.parameters()))
    frozen = _end_to_end(tmp_path, "optim.schedule=constant")
    frozen.train()
    assert not frozen.trains_dehazer and not frozen.dehazer.training and len(frozen.configure_optimizers().param_groups) == 1
    with torch.no_grad():  # both start from the file's weights
        torch.testing.assert_close(task.dehaze(batch["frames"]), frozen.dehaze(batch["frames"]))


def test_the_identity_control_has_the_dehazers_architecture_at_its_identity_start(tmp_path):
    control = _end_to_end(tmp_path, "dehazer.trainable=true", "dehazer.start=identity")
    trained = _end_to_end(tmp_path, "dehazer.trainable=true")
    frames = torch.rand(2, 3, 1, SIZE[1], SIZE[0])
    with torch.no_grad():
        torch.testing.assert_close(control.dehaze(frames), frames)  # the identity, same capacity
        assert (trained.dehaze(frames) - frames).abs().max() > 0.05
    assert [p.shape for p in control.dehazer.parameters()] == [p.shape for p in trained.dehazer.parameters()]
    with pytest.raises(ValueError, match="dehazer.trainable=true"):
        from duvio.config import check_train
        from duvio.config import compose_command

        check_train(compose_command("train", ["dehazer.checkpoint=x.pt", "dehazer.start=identity"]))


def _lightning_checkpoint(task: PoseTask, path) -> None:
    trainer = L.Trainer(logger=False, enable_checkpointing=False, enable_progress_bar=False)
    trainer.strategy.connect(task)
    trainer.save_checkpoint(path)


def test_the_dehazer_a_du_vio_checkpoint_fine_tuned_is_read_back_from_it(tmp_path):
    task = _end_to_end(tmp_path, "dehazer.trainable=true")
    with torch.no_grad():  # as fine-tuning would: off the file's weights
        task.dehazer.head.bias.add_(torch.tensor([0.1, -0.03]))
    _lightning_checkpoint(task, tmp_path / "du_vio.ckpt")
    spec, dehazer = load_dehazer(tmp_path / "du_vio.ckpt")
    assert spec == task.hparams.dehazer
    frames = torch.rand(2, 3, 1, SIZE[1], SIZE[0])
    task.eval()
    with torch.no_grad():
        torch.testing.assert_close(dehazer(frames.flatten(0, 1)).view_as(frames), task.dehaze(frames))
    _lightning_checkpoint(PoseTask(frames=FRAMES, model=SMALL), tmp_path / "u_vio.ckpt")
    with pytest.raises(ValueError, match="u_vio.ckpt: a U-VIO checkpoint"):
        read_dehazer(tmp_path / "u_vio.ckpt")


def test_the_fidelity_anchor_is_the_log_mse_plus_the_temporal_term():
    from duvio.tasks.dehaze import LOG_MSE_FLOOR

    task = PoseTask(frames=FRAMES, model=SMALL, dehazer={"name": "identity"},
                    dehazer_training={"lr": 1e-5, "fidelity_weight": 0.1, "temporal_weight": 100.0})
    clean = torch.rand(2, 4, 1, 8, 8)
    assert float(task.fidelity(clean, clean)) == pytest.approx(math.log(LOG_MSE_FLOOR), rel=1e-5)
    veiled = clean + 0.1  # a still veil: only the log-MSE sees it
    assert float(task.fidelity(veiled, clean)) == pytest.approx(math.log(0.01 + LOG_MSE_FLOOR), rel=1e-4)
    flicker = clean.clone()
    flicker[:, 1::2] += 0.01  # every other frame brighter: the change is off by 0.01 everywhere
    expected = (math.log(1e-4 + LOG_MSE_FLOOR) + math.log(LOG_MSE_FLOOR)) / 2 + 100.0 * 0.01  # the mean of the frames' logs
    assert float(task.fidelity(flicker, clean)) == pytest.approx(expected, rel=1e-4)


def test_a_cosine_schedule_saved_before_resumes_where_it_was():
    from duvio.tasks.schedule import CosineDecay

    def optimiser():
        return torch.optim.SGD([{"params": [torch.nn.Parameter(torch.zeros(1))], "lr": 1e-3}], lr=1e-3)

    old = torch.optim.lr_scheduler.CosineAnnealingLR(optimiser(), 10, eta_min=1e-4)
    for _ in range(4):
        old.optimizer.step()
        old.step()
    resumed = CosineDecay(optimiser(), 10, final_lr_ratio=0.1)
    resumed.load_state_dict(old.state_dict())
    resumed.optimizer.step()
    resumed.step()
    assert resumed.last_epoch == 5
    assert resumed.get_last_lr()[0] == pytest.approx(1e-4 + 0.9e-3 * (1 + math.cos(math.pi * 5 / 10)) / 2, rel=1e-9)


def test_keep_raw_starts_as_the_one_channel_network_and_learns_to_read_the_dehazed_frame(tmp_path):
    from duvio.config import check_train
    from duvio.deploy import PoseStep, export_task, pose_example
    from duvio.models.vio import widen_pair_conv1
    from duvio.config import compose_command

    torch.manual_seed(0)
    source = PoseTask.from_config(compose_command("train", ["experiment=quickstart", f"data.image_size=[{SIZE[0]},{SIZE[1]}]"]))
    source.net.set_camera(HARBOR_CAMERA)
    _lightning_checkpoint(source, tmp_path / "uvio.ckpt")
    task = _end_to_end(tmp_path, "dehazer.keep_raw=true", f"init_from={tmp_path / 'uvio.ckpt'}", "optim.schedule=constant")
    frames = torch.rand(2, 3, 1, SIZE[1], SIZE[0])
    imu, gyro = 0.1 * torch.randn(2, 2, source.net.inertial.window, 6), 0.01 * torch.randn(2, 2, 3)
    source.eval(), task.eval()
    with torch.no_grad():
        seen = task.dehaze(frames)
        assert seen.shape == (2, 3, 2, SIZE[1], SIZE[0])
        torch.testing.assert_close(seen[:, :, 0], frames[:, :, 0])  # the raw frame first, then the dehazed one
        torch.testing.assert_close(seen[:, :, 1:], task.dehazer(frames.flatten(0, 1)).view_as(frames))
        assert (seen[:, :, 1] - seen[:, :, 0]).abs().max() > 0.05
        torch.testing.assert_close(task(frames, imu, gyro_rotation=gyro)[0], source(frames, imu, gyro_rotation=gyro)[0])  # starts as U-VIO
    task.train()
    batch = {"frames": frames, "imu": imu, "gyro_rotation": gyro, "target": 0.01 * torch.randn(2, 2, 6)}
    task.training_step(batch, 0).backward()
    conv1 = task.net.visual.conv1[0].weight
    assert conv1.shape[1] == 4 and conv1.grad[:, 1::2].abs().sum() > 0  # the dehazed channels' filters learn
    end_to_end = _end_to_end(tmp_path, "dehazer.keep_raw=true", "dehazer.trainable=true", f"init_from={tmp_path / 'uvio.ckpt'}")
    end_to_end.train()
    end_to_end.training_step({**batch, "clean_frames": frames.clamp(0.1, 0.9)}, 0).backward()  # the anchor: the dehazed channel
    assert end_to_end.dehazer.head.weight.grad.abs().sum() > 0
    _lightning_checkpoint(task, tmp_path / "both.ckpt")
    loaded = PoseTask.load_from_checkpoint(tmp_path / "both.ckpt", map_location="cpu", weights_only=True).eval()
    task.eval()
    with torch.no_grad():
        torch.testing.assert_close(loaded(frames, imu, gyro_rotation=gyro)[0], task(frames, imu, gyro_rotation=gyro)[0])
    step, example = PoseStep(loaded), pose_example(loaded)
    assert example[0].shape[2] == 2  # the exported step takes the raw and the dehazed frame
    export_task(loaded, tmp_path / "export", ("torchscript",))
    with torch.no_grad():
        torch.testing.assert_close(torch.jit.load(str(tmp_path / "export" / "pose_step.pt"))(*example), step(*example))
    with pytest.raises(ValueError, match="dehazer.keep_raw"):
        check_train(compose_command("train", ["dehazer.keep_raw=true"]))
    with pytest.raises(ValueError, match="cannot widen a conv1 with 4 input channels"):
        widen_pair_conv1(conv1.detach(), 2)


def _anchored(weight: float, **model) -> PoseTask:
    return PoseTask(frames=FRAMES, model={**SMALL, **model}, vision_anchor=weight).train()


def test_the_vision_anchor_adds_the_fused_translations_distance_to_the_vision_only_answer():
    torch.manual_seed(7)
    task, batch = _anchored(2.0), _batch()
    fused, gap = task.vision_gap(batch["frames"], batch["imu"])
    both = task.net(batch["frames"], batch["imu"], modality="both")[0]
    vision = task.net(batch["frames"], batch["imu"], modality="vision")[0]
    torch.testing.assert_close(fused, both)
    by_hand = ((both[..., :3] - vision[..., :3]) ** 2).sum(-1).mean()
    assert float(by_hand) > 0 and float(gap) == pytest.approx(float(by_hand), rel=1e-5)
    pose = pose_loss(both, batch["target"], task.hparams.alpha)[0]
    assert float(task._step(batch, "train")) == pytest.approx(float(pose + 2.0 * by_hand), rel=1e-5)
    assert float(task._step(batch, "val")) == pytest.approx(float(pose), rel=1e-5)  # validation: the pose loss alone
    assert float(_anchored(0.0)._step(batch, "train")) != pytest.approx(float(task._step(batch, "train")))
    with pytest.raises(ValueError, match="vision_anchor"):
        _anchored(-1.0)


def test_the_vision_anchor_pulls_the_fused_answer_only_and_shares_the_dropout_masks():
    torch.manual_seed(8)
    task, batch = _anchored(1.0, lstm_layers=2, lstm_dropout=0.5, head_dropout=0.5), _batch()
    fused, gap = task.vision_gap(batch["frames"], batch["imu"])
    gap.backward()
    assert float(gap) > 0 and task.net.inertial.project.weight.grad.abs().sum() > 0
    with torch.no_grad():  # an inertial path that adds nothing: the fused answer is the vision-only one, dropout and all
        task.net.inertial.project.weight.zero_()
        task.net.inertial.project.bias.zero_()
    assert float(task.vision_gap(batch["frames"], batch["imu"])[1]) < 1e-12  # round-off only
    twice = [task.net(batch["frames"], batch["imu"])[0][..., :3] for _ in range(2)]  # masks drawn anew
    assert float(((twice[0] - twice[1]) ** 2).sum(-1).mean()) > 1e-6
    dropped = _anchored(1.0, modality_dropout=1.0)  # every window lost a modality: nothing to anchor
    assert float(dropped.vision_gap(batch["frames"], batch["imu"])[1]) == 0.0
