"""PoseTask: the loss, a training step, the frozen dehazer interface."""

import pytest
import torch

from duvio.models.dehazer import (
    DEHAZERS,
    IdentityDehazer,
    load_dehazer,
    read_dehazer,
    save_dehazer,
)
from duvio.tasks.pose import PoseTask, pose_loss
from tests.test_models import SMALL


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
    task = PoseTask(model=SMALL, lr=1e-3)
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
    task = PoseTask(model=SMALL, dehazer=spec)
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
