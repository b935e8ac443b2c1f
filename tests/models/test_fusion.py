"""The fusions of visual and inertial features: concat (the paper's) and VS-VIO's soft gate."""

import pytest
import torch

from duvio.config import ModelConfig
from duvio.models.fusion import ConcatFusion, SoftFusion, build_fusion
from duvio.models.vio import DUVIONet
from tests.models.test_vio import SIZE, SMALL


def test_concat_puts_the_features_side_by_side_and_soft_gates_each_of_them():
    g = torch.Generator().manual_seed(0)
    visual, inertial = torch.randn(2, 3, 5, generator=g), torch.randn(2, 3, 4, generator=g)
    joined = torch.cat([visual, inertial], dim=-1)
    assert torch.equal(ConcatFusion()(visual, inertial), joined)
    soft = SoftFusion(9)
    expected = joined * torch.sigmoid(joined @ soft.gate.weight.T + soft.gate.bias)
    torch.testing.assert_close(soft(visual, inertial), expected)
    with torch.no_grad():  # a gate that closes on the inertial features: they no longer reach the LSTM
        soft.gate.weight.zero_()
        soft.gate.bias.copy_(torch.tensor([30.0] * 5 + [-30.0] * 4))
    torch.testing.assert_close(soft(visual, inertial), torch.cat([visual, torch.zeros_like(inertial)], dim=-1), atol=1e-6, rtol=0)


def test_the_network_builds_its_fusion_from_the_config_and_concat_stays_the_default():
    assert ModelConfig().fusion == "concat"
    concat, soft = (DUVIONet(ModelConfig(**SMALL, fusion=f), SIZE).eval() for f in ("concat", "soft"))
    dim = SMALL["visual_dim"] + SMALL["inertial_dim"]
    extra = sum(p.numel() for p in soft.parameters()) - sum(p.numel() for p in concat.parameters())
    assert extra == dim * dim + dim  # the gate's Linear alone
    poses, _ = soft(torch.rand(2, 3, 1, 32, 64), torch.randn(2, 2, 11, 6))
    assert poses.shape == (2, 2, 6)
    soft.load_state_dict(soft.state_dict())
    assert not any("fusion" in key for key in concat.state_dict()), "checkpoints from before the option still load"
    with pytest.raises(ValueError, match="model.fusion='gated' is out of range"):
        build_fusion("gated", dim)


def test_a_masked_modality_stays_without_influence_through_the_soft_gate():
    torch.manual_seed(1)
    net = DUVIONet(ModelConfig(**SMALL, fusion="soft"), SIZE).eval()
    frames, imu = torch.rand(1, 3, 1, 32, 64), torch.randn(1, 2, 11, 6)
    vision, _ = net(frames, imu, modality="vision")
    torch.testing.assert_close(net(frames, 5 * torch.randn(1, 2, 11, 6), modality="vision")[0], vision)
