"""The pose network: the paper preset, overfitting, carried state, FlowNetS checkpoints."""

import pytest
import torch

from duvio.config import ModelConfig
from duvio.models.vio import FLOWNETS_LAYERS, DUVIONet, load_flownets_checkpoint
from duvio.tasks.pose import pose_loss

SIZE = (64, 32)
SMALL = dict(
    encoder_channels=[8, 8, 16, 16, 16, 16, 16, 16, 32], encoder_dropout=[0.0] * 9,
    visual_dim=32, inertial_channels=[8, 16, 16], inertial_dim=16, lstm_hidden=32, head_hidden=16,
    lstm_dropout=0.0, head_dropout=0.0,
)


def _count(module: torch.nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())


def test_the_paper_preset_has_the_specs_layers_part_by_part():
    """SPEC section 2 by hand: bias-free FlowNetS convs with BatchNorm, its Linear to 512 over 1024 x 4 x 8
    at 512 x 256 (16.8 M weights), the inertial convs and Linear, LSTM(768 -> 1024, 2 layers), MLP 1024-128-6."""
    net = DUVIONet(ModelConfig(), (512, 256))  # built only: no forward pass at the paper size
    widths, kernels = [2, 64, 128, 256, 256, 512, 512, 512, 512, 1024], [k for _, k, _ in FLOWNETS_LAYERS]
    convs = sum(cin * cout * k * k + 2 * cout for cin, cout, k in zip(widths, widths[1:], kernels))
    assert net.visual.feature_shape == (1024, 4, 8)
    assert _count(net.visual) == convs + 1024 * 4 * 8 * 512 + 512
    inertial = [6, 64, 128, 256]
    assert _count(net.inertial) == sum(cin * cout * 3 + 3 * cout for cin, cout in zip(inertial, inertial[1:])) + 256 * 11 * 256 + 256
    assert _count(net.lstm) == 4 * 1024 * (768 + 1024 + 2) + 4 * 1024 * (1024 + 1024 + 2)
    assert _count(net.head) == 1024 * 128 + 128 + 128 * 6 + 6
    assert _count(net) == pytest.approx(48e6, rel=0.02)  # SPEC: about 48 M
    small = DUVIONet(ModelConfig(), (128, 64)).eval()  # the same widths at a size that runs quickly
    poses, (h, c) = small(torch.rand(1, 3, 1, 64, 128), torch.randn(1, 2, 11, 6))
    assert poses.shape == (1, 2, 6) and h.shape == c.shape == (2, 1, 1024)


def test_wrong_input_size_is_a_clear_error():
    net = DUVIONet(ModelConfig(**SMALL), SIZE)
    with pytest.raises(ValueError, match=r"built for 64 x 32 \(W x H\) frames, got 128 x 64"):
        net(torch.rand(1, 3, 1, 64, 128), torch.randn(1, 2, 11, 6))
    with pytest.raises(ValueError, match="IMU windows"):
        net(torch.rand(1, 3, 1, 32, 64), torch.randn(1, 3, 11, 6))


def test_overfitting_one_window_drives_the_loss_near_zero():
    torch.manual_seed(0)
    net = DUVIONet(ModelConfig(**SMALL), SIZE)
    frames, imu = torch.rand(2, 6, 1, 32, 64), torch.randn(2, 5, 11, 6)
    target = 0.05 * torch.randn(2, 5, 6)
    optimizer = torch.optim.Adam(net.parameters(), lr=3e-3)
    first = None
    for _ in range(300):
        optimizer.zero_grad()
        loss, _, _ = pose_loss(net(frames, imu)[0], target)
        loss.backward()
        optimizer.step()
        first = first if first is not None else float(loss)
    assert float(loss) < 0.01 * first


def test_carried_state_equals_one_long_run():
    torch.manual_seed(1)
    net = DUVIONet(ModelConfig(**SMALL), SIZE).eval()
    frames, imu = torch.rand(1, 9, 1, 32, 64), torch.randn(1, 8, 11, 6)
    with torch.no_grad():
        whole, _ = net(frames, imu)
        first, state = net(frames[:, :5], imu[:, :4])
        second, _ = net(frames[:, 4:], imu[:, 4:], state)
    torch.testing.assert_close(torch.cat([first, second], dim=1), whole, atol=1e-6, rtol=1e-5)


@pytest.mark.parametrize("prior", [{}, {"gyro_prior": True}, {"gyro_prior": True, "gyro_correction": False}])
def test_a_masked_modality_has_no_influence_at_all(prior):
    torch.manual_seed(2)
    net = DUVIONet(ModelConfig(**SMALL, **prior), SIZE).eval()
    frames, imu, gyro = torch.rand(1, 4, 1, 32, 64), torch.randn(1, 3, 11, 6), 0.01 * torch.randn(1, 3, 3)
    other_frames, other_imu, other_gyro = torch.rand(1, 4, 1, 32, 64), torch.randn(1, 3, 11, 6), 0.01 * torch.randn(1, 3, 3)
    with torch.no_grad():
        both = net(frames, imu, modality="both", gyro_rotation=gyro)[0]
        vision = net(frames, imu, modality="vision", gyro_rotation=gyro)[0]
        inertial = net(frames, imu, modality="inertial", gyro_rotation=gyro)[0]
        assert not torch.equal(both, vision) and not torch.equal(both, inertial)
        assert not torch.equal(both, net(other_frames, imu, gyro_rotation=gyro)[0])
        assert not torch.equal(both, net(frames, other_imu, gyro_rotation=gyro)[0])
        assert torch.equal(vision, net(frames, other_imu, modality="vision", gyro_rotation=other_gyro)[0])
        assert torch.equal(inertial, net(other_frames, imu, modality="inertial", gyro_rotation=gyro)[0])
    frames.requires_grad_(), imu.requires_grad_(), gyro.requires_grad_()
    net(frames, imu, modality="vision", gyro_rotation=gyro)[0].sum().backward()
    assert frames.grad.abs().sum() > 0 and imu.grad.abs().sum() == 0 and (gyro.grad is None or gyro.grad.abs().sum() == 0)
    with pytest.raises(ValueError, match="modality"):
        net(frames, imu, modality="sonar", gyro_rotation=gyro)


def test_gyro_prior_starts_from_the_gyro_rotation_and_is_required():
    torch.manual_seed(3)
    net = DUVIONet(ModelConfig(**SMALL, gyro_prior=True), SIZE).eval()
    frames, imu, gyro = torch.rand(1, 4, 1, 32, 64), torch.randn(1, 3, 11, 6), 0.01 * torch.randn(1, 3, 3)
    with torch.no_grad():
        both = net(frames, imu, gyro_rotation=gyro)[0]
        vision = net(frames, imu, modality="vision", gyro_rotation=gyro)[0]
    torch.testing.assert_close(both[..., 3:], gyro)
    assert torch.count_nonzero(both[..., :3]) == 9
    torch.testing.assert_close(vision[..., 3:], torch.zeros_like(gyro))
    with pytest.raises(ValueError, match=r"gyro_prior needs gyro_rotation of shape \(1, 3, 3\), got None"):
        net(frames, imu)


def test_without_gyro_correction_the_rotation_is_the_gyros_wherever_the_imu_is_in():
    torch.manual_seed(6)
    net = DUVIONet(ModelConfig(**SMALL, gyro_prior=True, gyro_correction=False), SIZE).eval()
    with torch.no_grad():
        net.head[-1].bias.fill_(0.5)  # a trained head: its rotation outputs are not zero
    frames, imu, gyro = torch.rand(1, 4, 1, 32, 64), torch.randn(1, 3, 11, 6), 0.01 * torch.randn(1, 3, 3)
    with torch.no_grad():
        both = net(frames, imu, gyro_rotation=gyro)[0]
        vision = net(frames, imu, modality="vision", gyro_rotation=gyro)[0]
    torch.testing.assert_close(both[..., 3:], gyro, atol=0, rtol=0)
    assert bool((vision[..., 3:] - 0.5).abs().lt(0.5).all())  # without the IMU, the learned rotation
    corrected = DUVIONet(ModelConfig(**SMALL, gyro_prior=True), SIZE).eval()
    corrected.load_state_dict(net.state_dict())
    with torch.no_grad():
        assert not torch.allclose(corrected(frames, imu, gyro_rotation=gyro)[0][..., 3:], gyro)


def test_flownets_checkpoint_is_mapped_with_a_grayscale_conv1(tmp_path):
    net = DUVIONet(ModelConfig(**SMALL), SIZE)
    channels, previous, state = SMALL["encoder_channels"], 6, {}
    for (name, kernel, _), out in zip(FLOWNETS_LAYERS, channels):
        state[f"{name}.0.weight"] = torch.randn(out, previous, kernel, kernel)
        for stat in ("weight", "bias", "running_mean", "running_var"):
            state[f"{name}.1.{stat}"] = torch.rand(out)
        state[f"{name}.1.num_batches_tracked"] = torch.tensor(7)
        previous = out
    state["predict_flow6.weight"] = torch.randn(2, 32, 3, 3)  # decoder keys are ignored
    path = tmp_path / "flownets_bn_EPE2.459.pth.tar"
    torch.save({"arch": "flownets_bn", "state_dict": state, "div_flow": 20}, path)
    loaded = load_flownets_checkpoint(net.visual, path)
    assert "conv1.0.weight" in loaded and "predict_flow6.weight" not in loaded
    expected = state["conv1.0.weight"].view(8, 2, 3, 7, 7).sum(2)
    torch.testing.assert_close(net.visual.conv1[0].weight, expected)
    torch.testing.assert_close(net.visual.conv5_1[1].running_mean, state["conv5_1.1.running_mean"])
    stacked = DUVIONet(ModelConfig(**SMALL), SIZE, frame_channels=2)  # raw and dehazed: the raw channel takes the filters
    load_flownets_checkpoint(stacked.visual, path)
    torch.testing.assert_close(stacked.visual.conv1[0].weight[:, 0::2], expected)
    assert not stacked.visual.conv1[0].weight[:, 1::2].any()
    with pytest.raises(FileNotFoundError, match="model.flownets_checkpoint"):
        load_flownets_checkpoint(net.visual, tmp_path / "missing.pth.tar")


def test_modality_dropout_trains_on_single_modality_inputs():
    torch.manual_seed(4)
    net = DUVIONet(ModelConfig(**SMALL, gyro_prior=True, modality_dropout=1.0), SIZE).train()
    frames, imu, gyro = torch.rand(16, 3, 1, 32, 64), torch.randn(16, 2, 11, 6), 0.01 * torch.randn(16, 2, 3)
    with torch.no_grad():
        dropped = net(frames, imu, gyro_rotation=gyro)[0]
        vision = net(frames, imu, modality="vision", gyro_rotation=gyro)[0]
        inertial = net(frames, imu, modality="inertial", gyro_rotation=gyro)[0]
    is_vision = torch.isclose(dropped, vision, atol=1e-6).flatten(1).all(1)
    is_inertial = torch.isclose(dropped, inertial, atol=1e-6).flatten(1).all(1)
    assert bool((is_vision ^ is_inertial).all()) and 0 < int(is_vision.sum()) < 16  # each window lost one, both kinds
    net.eval()  # never at inference
    with torch.no_grad():
        torch.testing.assert_close(net(frames, imu, gyro_rotation=gyro)[0], net(frames, imu, modality="both", gyro_rotation=gyro)[0])
        assert not torch.allclose(net(frames, imu, gyro_rotation=gyro)[0], net(frames, imu, modality="vision", gyro_rotation=gyro)[0])


@pytest.mark.gpu
def test_the_network_runs_under_cuda_bf16_autocast_like_on_the_cpu():
    torch.manual_seed(5)
    net = DUVIONet(ModelConfig(**SMALL, gyro_prior=True), SIZE).eval()
    frames, imu, gyro = torch.rand(2, 4, 1, 32, 64), torch.randn(2, 3, 11, 6), 0.01 * torch.randn(2, 3, 3)
    with torch.no_grad():
        reference = net(frames, imu, gyro_rotation=gyro)[0]
        net.cuda()
        with torch.autocast("cuda", dtype=torch.bfloat16):
            on_gpu = net(frames.cuda(), imu.cuda(), gyro_rotation=gyro.cuda())[0]
    torch.testing.assert_close(on_gpu.float().cpu(), reference, atol=2e-2, rtol=5e-2)
