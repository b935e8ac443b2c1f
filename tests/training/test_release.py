"""The released weights (experiments/motion_from_images/uvio_motion.ckpt and the dehazer `make demo` puts in front
of it) load with today's code, hold the model card's settings and answer as recorded."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from duvio.models.dehazer import load_dehazer
from duvio.models.derotation import HARBOR_CAMERA
from duvio.tasks.pose import PoseTask
from tests.training.record_release_window import RECORD, RELEASED, REPO, motions


@pytest.fixture(scope="module")
def released() -> PoseTask:
    return PoseTask.load_from_checkpoint(RELEASED, map_location="cpu", weights_only=True)


def test_the_release_holds_the_model_cards_settings(released):
    model = released.hparams.model
    assert released.frames["image_size"] == [128, 96] and released.dehazer is None  # U-VIO at 128 x 96
    assert model["gyro_prior"] and not model["gyro_correction"]  # the rotation from the gyro
    assert model["derotate"] and model["fusion"] == "concat"  # frames turned back by the gyro, the paper's fusion
    assert released.net.camera.tolist() == pytest.approx(HARBOR_CAMERA)
    assert list(model["encoder_channels"]) == [16, 32, 64, 64, 128, 128, 128, 128, 256]  # the small network
    assert sum(p.numel() for p in released.net.parameters()) == pytest.approx(2.1e6, rel=0.05)
    assert released.net.inertial.window == 11 and np.all(np.isfinite(released.train_mean_translation.numpy()))
    assert released.hparams.vision_anchor == 1.0  # trained with the fused translation pulled toward the images' own


def test_the_release_is_what_experiment_motion_trains(released):
    from duvio.config import compose_command

    motion = compose_command("train", ["experiment=motion"])
    assert released.frames["image_size"] == list(motion.data.image_size)
    assert released.hparams.vision_anchor == motion.optim.vision_anchor and released.hparams.alpha == motion.optim.alpha
    assert {key: released.hparams.model[key] for key in motion.model} == dict(motion.model)


def test_the_release_answers_one_window_as_recorded(released):
    """Recorded with ``python -m tests.training.record_release_window``; a schema or network change
    that alters the release's answers fails here."""
    recorded = json.loads(RECORD.read_text())
    assert recorded["checkpoint"] == RELEASED.name
    np.testing.assert_allclose(motions(released), recorded["motions"], rtol=1e-4, atol=1e-6)


def released_dehazer() -> Path:
    """The dehazer ``make demo`` puts in front of the release: the Makefile's ``RELEASED_DEHAZER``."""
    (line,) = [line for line in (REPO / "Makefile").read_text().splitlines() if line.startswith("RELEASED_DEHAZER :=")]
    return REPO / line.split(":=")[1].strip()


def test_the_released_dehazer_is_sized_as_the_release_and_leaves_a_clean_frame_alone(released):
    spec, generator = load_dehazer(released_dehazer())
    assert spec["frames"]["image_size"] == released.frames["image_size"] and spec["output"] == "flakes"
    y, x = torch.meshgrid(torch.linspace(0, 1, 96), torch.linspace(0, 1, 128), indexing="ij")
    clean = (0.5 + 0.3 * torch.sin(25 * x) * torch.cos(17 * y))[None, None]  # a textured, clear frame
    with torch.no_grad():
        restored = generator(clean)
    psnr = 10 * torch.log10(1 / (restored - clean).square().mean())
    assert psnr > 35, f"{psnr:.1f} dB"


def test_the_released_dehazer_takes_bright_flakes_off_a_frame():
    """The release's snow remover takes a good share of 30 small bright blobs (marine snow) off a textured frame."""
    _, generator = load_dehazer(released_dehazer())
    y, x = torch.meshgrid(torch.arange(96.0), torch.arange(128.0), indexing="ij")
    clean = 0.5 + 0.3 * torch.sin(25 * x / 127) * torch.cos(17 * y / 95)
    centres = torch.rand(30, 2, generator=torch.Generator().manual_seed(0)) * torch.tensor([96.0, 128.0])
    snow = sum(0.4 * torch.exp(-((y - cy) ** 2 + (x - cx) ** 2) / 2) for cy, cx in centres)
    snowy = (clean + snow).clamp(0, 1)[None, None]
    with torch.no_grad():
        restored = generator(snowy)
    left = (restored - clean).square().sum() / (snowy - clean).square().sum()
    assert left < 0.6, f"{left:.2f} of the snow's energy left"
