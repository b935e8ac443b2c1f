"""Byte dropout: the share it drops, its gradient, its seeding, and eval mode."""

import pytest
import torch
from torch import nn

from duvio.models.dropout import LEVELS, ByteDropout, byte_dropout


def test_byte_dropout_drops_the_rounded_share_and_scales_the_rest():
    torch.manual_seed(0)
    x = torch.rand(1_000_000) + 1.0
    for p in (0.2, 0.5, 0.9):
        dropped = round(p * LEVELS)
        y = byte_dropout(x, p)
        share = (y == 0).double().mean().item()
        sigma = (dropped / LEVELS * (1 - dropped / LEVELS) / x.numel()) ** 0.5
        assert share == pytest.approx(dropped / LEVELS, abs=5 * sigma)
        kept = y != 0
        torch.testing.assert_close(y[kept], x[kept] * LEVELS / (LEVELS - dropped))
        assert (y.mean() / x.mean()).item() == pytest.approx(1.0, abs=0.01)  # unbiased in expectation


def test_byte_dropout_passes_the_gradient_through_the_kept_elements_only():
    torch.manual_seed(1)
    x = torch.rand(4, 8, 16, 16).contiguous(memory_format=torch.channels_last).requires_grad_()
    y = byte_dropout(x, 0.2)
    assert y.is_contiguous(memory_format=torch.channels_last) and y.shape == x.shape
    y.backward(torch.ones_like(y))
    torch.testing.assert_close(x.grad, (y != 0).float() * LEVELS / (LEVELS - round(0.2 * LEVELS)))


def test_byte_dropout_masks_are_seeded_and_differ_between_calls():
    x = torch.ones(64, 64)
    torch.manual_seed(3)
    first, second = byte_dropout(x, 0.5), byte_dropout(x, 0.5)
    torch.manual_seed(3)
    assert torch.equal(byte_dropout(x, 0.5), first) and not torch.equal(first, second)


def test_byte_dropout_is_the_identity_in_eval_and_at_zero_and_refuses_bad_probabilities():
    x = torch.rand(10, 10)
    layer = ByteDropout(0.3).eval()
    assert layer(x) is x and byte_dropout(x, 0.0) is x and byte_dropout(x, 0.001) is x  # 0.001 rounds to 0/256
    assert torch.equal(byte_dropout(x, 1.0), torch.zeros_like(x))
    with pytest.raises(ValueError, match=r"in \[0, 1\]"):
        byte_dropout(x, 1.5)
    assert ByteDropout(0.3).state_dict() == nn.Dropout(0.3).state_dict() == {}
