"""The dehazer: backbones, generator, discriminator, GAN step, metrics, baselines."""

import math

import lightning as L
import pytest
import torch
import torch.nn.functional as F
import torchvision.models as tvm
from torch.utils.data import DataLoader

from duvio.evaluation.classical_dehazers import BASELINES, clahe, dark_channel_prior
from duvio.image_metrics import change_correlation, image_metrics
from duvio.models import backbones
from duvio.models.backbones import BACKBONES, create_backbone
from duvio.models.dehazer import (
    DehazeGenerator,
    PatchDiscriminator,
    build_dehazer,
    dehaze_frames,
    load_dehazer,
    save_dehazer,
)
from duvio.models.dehazer import NOISE_BOUND
from duvio.config import ModelConfig
from duvio.models.vio import DUVIONet, FlowNetSEncoder
from duvio.tasks.dehaze import LOG_MSE_FLOOR, SNOW_FLOOR, DehazeGAN, PoseFeatureLoss, PoseReadLoss, log_mse, pose_pairs, relative_error, temporal_l1


@pytest.mark.parametrize(("name", "channels"), [*((name, 1) for name in BACKBONES), ("mobilenet_v2", 3)])
def test_every_backbone_carries_a_frame_of_any_size_through_its_maps_exactly(name, channels):
    """40 x 72 is not a multiple of 32: padded, then cropped. Untrained, the generator is the identity;
    with a log-gain bias of log(0.5) it halves every pixel, so the maps reach every pixel of the frame."""
    generator = DehazeGenerator(name, in_channels=channels, decoder_channels=[32, 16, 16, 8, 8], output="affine").eval()
    images = torch.rand(2, channels, 40, 72)
    with torch.no_grad():
        torch.testing.assert_close(generator(images), images)
        generator.head.bias.copy_(torch.tensor([math.log(0.5)] * channels + [0.0] * channels))  # gains, then offsets
        torch.testing.assert_close(generator(images), 0.5 * images)


def test_unknown_backbone_lists_the_known_ones():
    with pytest.raises(ValueError, match="known: \\['densenet121', 'resnet50', 'mobilenet_v2', 'vgg16', 'vit_b_16'\\]"):
        create_backbone("efficientnet")


@pytest.mark.parametrize("name", ["densenet121", "mobilenet_v2", "resnet50"])
def test_local_weights_file_is_loaded_and_the_first_conv_adapted(name, tmp_path):
    reference = getattr(tvm, name)(weights=None)
    path = tmp_path / f"{name}.pth"
    torch.save(reference.state_dict(), path)
    backbone = create_backbone(name, in_channels=1, weights_path=path)
    first_rgb = next(m for m in reference.modules() if isinstance(m, torch.nn.Conv2d)).weight
    first_gray = next(m for m in backbone.modules() if isinstance(m, torch.nn.Conv2d)).weight
    torch.testing.assert_close(first_gray, first_rgb.sum(dim=1, keepdim=True))
    with pytest.raises(FileNotFoundError):
        create_backbone(name, weights_path=tmp_path / "missing.pth")


def test_pretrained_without_network_says_how_to_provide_the_file(monkeypatch):
    build, weights, split = backbones.BUILDERS["mobilenet_v2"]

    def offline(*args, **kwargs):
        raise OSError("no network")

    monkeypatch.setattr(type(weights), "get_state_dict", offline)
    with pytest.raises(ValueError, match=r"weights_path=/path/to/mobilenet_v2-.*\.pth"):
        create_backbone("mobilenet_v2", pretrained=True)


def test_patch_discriminator_gives_patch_logits():
    logits = PatchDiscriminator(conditional=True)(torch.rand(2, 1, 256, 256), torch.rand(2, 1, 256, 256))
    assert logits.shape == (2, 1, 30, 30)


def test_a_gan_step_changes_both_networks_and_logs_finite_losses():
    torch.manual_seed(0)
    gan = DehazeGAN(generator={"backbone": "mobilenet_v2", "decoder_channels": [32, 16, 16, 8, 8]}, disc_width=8)
    before = {k: v.clone() for k, v in gan.state_dict().items() if k.startswith(("generator.", "discriminator."))}
    clean = torch.rand(4, 1, 32, 64)
    batches = [{"degraded": (clean * 0.5 + 0.3), "clean": clean}]
    trainer = L.Trainer(max_steps=2, logger=False, enable_checkpointing=False, enable_progress_bar=False, accelerator="cpu")
    trainer.fit(gan, train_dataloaders=DataLoader(batches, batch_size=None))
    changed = {k.split(".")[0] for k, v in gan.state_dict().items() if k in before and not torch.equal(v, before[k])}
    assert changed == {"generator", "discriminator"}
    for key in ("train/loss_g", "train/loss_d", "train/l1", "train/adversarial"):
        assert math.isfinite(float(trainer.callback_metrics[key]))
    assert trainer.global_step == 2  # two optimisers, one batch: global_step counts both


def test_metrics_against_hand_computed_values():
    metrics = image_metrics()
    clean = torch.full((2, 1, 32, 32), 100.0)
    metrics.update(clean + 10.0, clean)
    values = metrics.compute()
    assert float(values["mse"]) == pytest.approx(100.0)
    assert float(values["rmse"]) == pytest.approx(10.0)
    assert float(values["psnr"]) == pytest.approx(20 * math.log10(255 / 10), abs=0.01)  # 28.13 dB
    metrics.reset()
    textured = torch.rand(2, 1, 32, 32) * 255
    metrics.update(textured, textured)
    assert float(metrics.compute()["ssim"]) == pytest.approx(1.0, abs=1e-4)
    metrics.reset()
    errors = torch.tensor([1.0, 10.0]).view(2, 1, 1, 1)  # one image off by 1, one by 10, over two batches
    for k in range(2):
        metrics.update(clean[k : k + 1] + errors[k], clean[k : k + 1])
    values = metrics.compute()
    per_image = [20 * math.log10(255 / e) for e in (1.0, 10.0)]
    assert float(values["psnr"]) == pytest.approx(sum(per_image) / 2, abs=0.01)  # 38.13 dB: the mean per image
    assert float(values["psnr_pooled"]) == pytest.approx(10 * math.log10(255**2 / 50.5), abs=0.01)  # 31.11 dB


def test_the_change_correlation_ignores_gain_and_offset_and_falls_with_noise_and_a_moving_veil():
    g = torch.Generator().manual_seed(9)
    first, second = torch.rand(3, 1, 24, 32, generator=g), torch.rand(3, 1, 24, 32, generator=g)
    torch.testing.assert_close(change_correlation(first, second, first, second), torch.ones(3))
    gained = change_correlation(0.3 * first + 0.4, 0.3 * second + 0.4, first, second)
    torch.testing.assert_close(gained, torch.ones(3))  # a gain and an offset (a still veil) leave it at 1
    torch.testing.assert_close(change_correlation(second, first, first, second), -torch.ones(3))  # the change reversed
    noise = 0.2 * torch.randn(3, 1, 24, 32, generator=g)
    noisy = change_correlation(first, second + noise, first, second)
    change, truth = (second + noise - first).flatten(1), (second - first).flatten(1)
    expected = torch.stack([torch.corrcoef(torch.stack([c, t]))[0, 1] for c, t in zip(change, truth)])
    torch.testing.assert_close(noisy, expected, atol=1e-5, rtol=0)  # Pearson's r
    assert 0.5 < float(noisy.min()) < 1.0
    ramp = torch.linspace(0, 1, 32).expand(3, 1, 24, 32)
    moving_veil = change_correlation(first, 0.2 * second + 0.8 * ramp, first, second)
    assert float(moving_veil.max()) < float(noisy.min())


def test_classical_baselines_run_and_dark_channel_prior_undoes_haze():
    torch.manual_seed(0)
    clean = torch.nn.functional.avg_pool2d(torch.rand(2, 1, 64, 96), 3, 1, 1) * 0.6
    clean[..., ::6, ::6] = 0.0  # the prior: every patch holds a dark pixel
    transmission = torch.full_like(clean, 0.5)
    transmission[..., :16, :16] = 0.0  # a region at "infinity" shows the airlight
    hazy = clean * transmission + 0.8 * (1 - transmission)  # I = J t + A (1 - t), A = 0.8
    for name, method in BASELINES.items():
        restored = method(hazy)
        assert restored.shape == hazy.shape and 0.0 <= float(restored.min()) <= float(restored.max()) <= 1.0, name
    seen = transmission > 0
    error = lambda x: float(((x - clean)[seen] ** 2).mean())  # noqa: E731
    assert error(dark_channel_prior(hazy)) < 0.25 * error(hazy)
    assert float(clahe(hazy).std()) > float(hazy.std())


def test_generator_dehazer_file_round_trip(tmp_path):
    spec = {"name": "generator", "backbone": "mobilenet_v2", "decoder_channels": [32, 16, 16, 8, 8]}
    generator = DehazeGenerator(**{k: v for k, v in spec.items() if k != "name"})
    save_dehazer(tmp_path / "dehazer.pt", spec, generator)
    loaded_spec, module = load_dehazer(tmp_path / "dehazer.pt")
    images = torch.rand(1, 1, 32, 64)
    assert loaded_spec == spec and not module.training
    torch.testing.assert_close(module(images), generator.eval()(images))


def _reading_previous_frame() -> DehazeGenerator:
    """A generator that reads the previous frame, its head moved off the identity so that what it reads shows."""
    torch.manual_seed(0)
    generator = DehazeGenerator("mobilenet_v2", decoder_channels=[16, 8, 8, 8, 8], output="affine", previous_frame=True).eval()
    with torch.no_grad():
        torch.nn.init.normal_(generator.head.weight, std=0.05)
    return generator


def test_a_dehazer_that_reads_the_previous_frame_sees_it_and_a_first_frame_stands_for_its_own():
    untrained = DehazeGenerator("mobilenet_v2", decoder_channels=[16, 8, 8, 8, 8], output="affine", previous_frame=True).eval()
    assert untrained.encoder.stages[0][0][0].in_channels == 2  # the previous frame, then the frame
    g = torch.Generator().manual_seed(3)
    frames = torch.rand(2, 4, 1, 32, 64, generator=g)  # (B, T, 1, H, W): two windows of four frames
    before = torch.rand(2, 1, 32, 64, generator=g)
    with torch.no_grad():
        assert torch.equal(untrained(frames[:, 1], frames[:, 0]), frames[:, 1])  # untrained: the identity, whatever came before
        generator = _reading_previous_frame()
        one, two = frames[:, 1], frames[:, 0]
        assert (generator(one, two) - generator(one, before)).abs().max() > 1e-3  # what came before changes the frame
        torch.testing.assert_close(generator(one), generator(one, one))  # no predecessor: the frame stands for its own
        dehazed = dehaze_frames(generator, frames)
        for t in range(1, 4):
            torch.testing.assert_close(dehazed[:, t], generator(frames[:, t], frames[:, t - 1]))
        torch.testing.assert_close(dehazed[:, 0], generator(frames[:, 0]))
        torch.testing.assert_close(dehaze_frames(generator, frames, before)[:, 0], generator(frames[:, 0], before))
        one_frame = DehazeGenerator("mobilenet_v2", decoder_channels=[16, 8, 8, 8, 8], output="affine").eval()
        torch.nn.init.normal_(one_frame.head.weight, std=0.05)
        torch.testing.assert_close(dehaze_frames(one_frame, frames, before), one_frame(frames.flatten(0, 1)).view_as(frames))
    with pytest.raises(ValueError, match="reads one frame at a time"):
        one_frame(frames[:, 1], frames[:, 0])


def test_a_dehazer_file_keeps_that_it_reads_the_previous_frame(tmp_path):
    generator = _reading_previous_frame()
    spec = {"name": "generator", "backbone": "mobilenet_v2", "decoder_channels": [16, 8, 8, 8, 8], "output": "affine", "previous_frame": True}
    save_dehazer(tmp_path / "dehazer.pt", spec, generator)
    _, module = load_dehazer(tmp_path / "dehazer.pt")
    frames, before = torch.rand(1, 1, 32, 64), torch.rand(1, 1, 32, 64)
    assert module.previous_frame
    torch.testing.assert_close(module(frames, before), generator(frames, before))


def test_a_gan_that_reads_the_previous_frame_restores_a_first_frame_alone_and_the_next_after_it():
    torch.manual_seed(0)
    gan = DehazeGAN(generator={"backbone": "mobilenet_v2", "decoder_channels": [16, 8, 8, 8, 8], "output": "affine",
                               "previous_frame": True}, disc_width=8, scenarios=("turbid",), temporal_weight=1.0).eval()
    torch.nn.init.normal_(gan.generator.head.weight, std=0.05)
    first, following = torch.rand(2, 1, 32, 32), torch.rand(2, 1, 32, 32)
    batch = {"clean": first, "degraded": 0.5 * first, "clean_next": following, "degraded_next": 0.5 * following}
    with torch.no_grad():
        degraded, clean, restored, maps = gan._restore_pairs(batch)
        torch.testing.assert_close(degraded, torch.cat([0.5 * first, 0.5 * following]))
        torch.testing.assert_close(clean, torch.cat([first, following]))
        torch.testing.assert_close(restored[:2], gan.generator(0.5 * first))
        torch.testing.assert_close(restored[2:], gan.generator(0.5 * following, 0.5 * first))
        torch.testing.assert_close(gan.generator.restore(degraded, maps), restored)  # the maps it restored with
        torch.testing.assert_close(gan._restore_pairs({"clean": first, "degraded": 0.5 * first})[2], gan.generator(0.5 * first))


def test_the_dehazer_config_builds_a_generator_that_reads_the_previous_frame_when_asked():
    from duvio.config import compose_command

    overrides = ["dehazer/backbone=mobilenet_v2", "data.root=unused", "dehazer.previous_frame=true"]
    gan = DehazeGAN.from_config(compose_command("train_dehazer", overrides))
    assert gan.generator.previous_frame and gan.hparams.generator["previous_frame"] is True


def test_a_perceptual_term_without_local_vgg_weights_is_refused():
    generator = {"backbone": "mobilenet_v2", "decoder_channels": [16, 8, 8, 8, 8]}
    with pytest.raises(ValueError, match="perceptual_weights_path"):
        DehazeGAN(generator=generator, perceptual_weight=1.0)


@pytest.mark.parametrize(("channels", "mean"), [(1, [0.449]), (3, [0.485, 0.456, 0.406])])
def test_input_normalisation_follows_the_channel_count(channels, mean):
    backbone = create_backbone("mobilenet_v2", in_channels=channels)
    assert backbone.mean.flatten().tolist() == pytest.approx(mean, abs=1e-3)


def _vgg16_file(path, seed: int):
    """A torchvision VGG-16 state dict with random features; the classifier, which the perceptual term
    never uses, stored as zero-stride tensors so that the file stays small."""
    torch.manual_seed(seed)
    state = tvm.vgg16(weights=None).state_dict()
    state = {k: (torch.zeros(1).expand(v.shape) if k.startswith("classifier.") else v) for k, v in state.items()}
    torch.save(state, path)
    return path


def test_the_perceptual_term_compares_frozen_vgg_features_from_the_local_file(tmp_path):
    from duvio.tasks.dehaze import PerceptualLoss

    first, second = _vgg16_file(tmp_path / "a.pth", 0), _vgg16_file(tmp_path / "b.pth", 1)
    loss = PerceptualLoss(str(first))
    features = loss.features(torch.rand(1, 1, 64, 96))
    assert [f.shape[1:] for f in features] == [(64, 32, 48), (128, 16, 24), (256, 8, 12)]  # strides 2, 4 and 8
    conv1 = torch.load(first, weights_only=True)["features.0.weight"].sum(dim=1, keepdim=True)
    assert torch.allclose(next(p for p in loss.parameters() if p.ndim == 4), conv1)  # the file's filters, for gray input
    g = torch.Generator().manual_seed(0)
    target, output = torch.rand(2, 1, 64, 96, generator=g), torch.rand(2, 1, 64, 96, generator=g).requires_grad_()
    assert float(loss(target, target)) == pytest.approx(0.0, abs=1e-10)
    value = loss(output, target)
    assert value.item() > 0 and loss(target, output).item() == pytest.approx(value.item())
    assert PerceptualLoss(str(second))(output, target).item() != pytest.approx(value.item())
    value.backward()
    assert output.grad.abs().sum() > 0 and all(p.grad is None and not p.requires_grad for p in loss.parameters())
    assert not loss.train().training
    generator = {"backbone": "mobilenet_v2", "decoder_channels": [16, 8, 8, 8, 8]}
    gan = DehazeGAN(generator=generator, perceptual_weight=2.0, perceptual_weights_path=str(first))
    assert isinstance(gan.perceptual, PerceptualLoss)
    optimised = {id(p) for group in gan.configure_optimizers()[0].param_groups for p in group["params"]}
    assert not optimised & {id(p) for p in gan.perceptual.parameters()}


@pytest.mark.parametrize("output", ["affine", "affine_residual", "affine_snow", "flakes", "residual"])
def test_an_untrained_generator_is_the_identity_and_learns_a_correction(output):
    torch.manual_seed(0)
    generator = DehazeGenerator("mobilenet_v2", decoder_channels=[32, 16, 16, 8, 8], output=output)
    images = torch.rand(2, 1, 40, 72)  # padded to 64 x 96 inside, cropped back
    with torch.no_grad():
        assert torch.equal(generator.eval()(images), images)
    target = (images * 0.8).clamp(0, 1)
    optimizer = torch.optim.Adam(generator.parameters(), lr=1e-3)
    generator.train()
    for _ in range(5):
        optimizer.zero_grad()
        loss = torch.nn.functional.l1_loss(generator(images), target)
        loss.backward()
        optimizer.step()
    with torch.no_grad():
        assert not torch.equal(generator.eval()(images), images)
    assert generator.head.weight.grad.abs().sum() > 0


def test_a_dehazer_file_without_an_output_key_is_rebuilt_as_it_was_written():
    spec = {"name": "generator", "backbone": "mobilenet_v2", "decoder_channels": [32, 16, 16, 8, 8]}
    assert build_dehazer(spec).output == "sigmoid"
    assert build_dehazer({**spec, "output": "residual"}).output == "residual"
    with pytest.raises(ValueError, match="unknown generator output 'tanh'"):
        build_dehazer({**spec, "output": "tanh"})


def test_the_dehazer_config_builds_an_affine_generator_by_default():
    from duvio.tasks.dehaze import DehazeGAN
    from duvio.config import compose_command

    gan = DehazeGAN.from_config(compose_command("train_dehazer", ["dehazer/backbone=mobilenet_v2", "data.root=unused"]))
    assert gan.generator.output == "affine" and gan.hparams.generator["output"] == "affine"
    assert gan.generator.head.out_channels == 2  # log gain and offset of the one gray channel


@pytest.mark.parametrize(("output", "bias", "expected"), [
    ("residual", [0.1], lambda x: x + 0.1),
    ("affine", [math.log(0.5), 0.1], lambda x: 0.5 * x + 0.1),  # gain and offset carry fine detail at full size
    # the noise estimate 0.2 tanh(0.5) removed before the gain: the gain does not amplify what it removed
    ("affine_residual", [math.log(1.1), 0.11, 0.5], lambda x: 1.1 * (x - NOISE_BOUND * math.tanh(0.5)) + 0.11),
    # and a flake layer of 0.05, removed with the noise before the gain
    ("affine_snow", [math.log(1.1), 0.11, 0.5, 0.05], lambda x: (1.1 * (x - NOISE_BOUND * math.tanh(0.5) - 0.05) + 0.11).clamp(0, 1)),
    ("flakes", [0.05], lambda x: (x - 0.05).clamp(0, 1)),  # the flake layer alone
])
def test_a_dehazer_computes_its_maps_at_its_training_size(output, bias, expected):
    torch.manual_seed(0)
    spec = {"name": "generator", "backbone": "mobilenet_v2", "decoder_channels": [32, 16, 16, 8, 8], "output": output,
            "frames": {"image_size": [64, 32], "cache_size": None}}
    generator = build_dehazer(spec).eval()
    assert generator.work_size == (64, 32)
    assert build_dehazer({**spec, "output": "sigmoid"}).work_size is None
    images = 0.8 * torch.rand(1, 1, 64, 128)  # twice the training size
    with torch.no_grad():
        assert torch.equal(generator(images), images)  # untrained: the identity at any size
        generator.head.bias.copy_(torch.tensor(bias))  # constant maps, computed at 64 x 32 and applied at 128 x 64
        torch.testing.assert_close(generator(images), expected(images))
        same = torch.rand(1, 1, 32, 64)
        torch.testing.assert_close(generator(same), expected(same).clamp(0, 1))  # at the training size: no resampling

def test_the_affine_residual_head_bounds_its_noise_estimate():
    generator = DehazeGenerator("mobilenet_v2", decoder_channels=[32, 16, 16, 8, 8], output="affine_residual").eval()
    assert generator.head.out_channels == 3  # log gain, offset, noise of the one gray channel
    images = 0.5 + 0.1 * torch.rand(1, 1, 32, 64)
    with torch.no_grad():
        generator.head.bias.copy_(torch.tensor([0.0, 0.0, 50.0]))  # an absurd noise map saturates at the bound
        torch.testing.assert_close(generator(images), images - NOISE_BOUND)


def test_the_flake_layer_is_the_snow_heads_last_map_and_learns_where_the_flakes_are():
    torch.manual_seed(0)
    generator = DehazeGenerator("mobilenet_v2", decoder_channels=[16, 8, 8, 8, 8], output="affine_snow")
    assert generator.head.out_channels == 4
    with pytest.raises(ValueError, match="no flake layer"):
        DehazeGenerator("mobilenet_v2", decoder_channels=[16, 8, 8, 8, 8], output="affine_residual").flakes(torch.zeros(1, 3, 8, 8))
    maps = torch.arange(4.0).view(1, 4, 1, 1).expand(1, 4, 8, 8)
    assert torch.equal(generator.flakes(maps), torch.full((1, 1, 8, 8), 3.0))
    remover = DehazeGenerator("mobilenet_v2", decoder_channels=[16, 8, 8, 8, 8], output="flakes")
    assert remover.head.out_channels == 1 and torch.equal(remover.flakes(maps[:, 3:]), maps[:, 3:]), "its one map is the layer"
    share = torch.zeros(4, 1, 32, 32)
    share[:, :, 8:11, 20:23] = 0.6  # a flake at one place in every frame
    images = (0.3 + 0.05 * torch.rand(4, 1, 32, 32) + share).clamp(0, 1)
    optimizer = torch.optim.Adam(generator.parameters(), lr=1e-3)
    losses = []
    for _ in range(30):
        optimizer.zero_grad()
        loss = relative_error(generator.flakes(generator.maps(images)), share)
        loss.backward()
        optimizer.step()
        losses.append(float(loss.detach()))
    assert losses[0] == pytest.approx(1.0) and losses[-1] < 0.2


@pytest.mark.parametrize("output", ["affine_snow", "flakes"])
def test_the_snow_term_holds_the_flake_layer_to_the_snows_share_and_needs_a_flake_layer(output):
    generator = {"backbone": "mobilenet_v2", "decoder_channels": [16, 8, 8, 8, 8], "output": "affine_residual"}
    with pytest.raises(ValueError, match="affine_snow, flakes"):
        DehazeGAN(generator=generator, snow_weight=1.0)
    torch.manual_seed(0)
    gan = DehazeGAN(generator={**generator, "output": output}, disc_width=8, scenarios=("turbid",), snow_weight=10.0)
    clean, following = torch.rand(2, 1, 32, 32), torch.rand(2, 1, 32, 32)
    snow, snow_next = torch.zeros(2, 1, 32, 32), torch.zeros(2, 1, 32, 32)
    snow[:, :, 4:6, 4:6], snow_next[:, :, 5:7, 4:6] = 0.5, 0.5
    batch = {"clean": clean, "degraded": (clean + snow).clamp(0, 1), "clean_next": following,
             "degraded_next": (following + snow_next).clamp(0, 1), "snow": snow, "snow_next": snow_next,
             "scenario": torch.zeros(2, dtype=torch.long)}
    trainer = L.Trainer(logger=False, enable_progress_bar=False, accelerator="cpu", max_steps=2, enable_checkpointing=False)
    trainer.fit(gan, DataLoader([batch], batch_size=None))
    energy = float(snow.square().sum() + snow_next.square().sum())
    expected = energy / (energy + SNOW_FLOOR**2 * 4 * 32 * 32)  # a flake layer still near zero: just under 1
    assert float(trainer.callback_metrics["train/snow"]) == pytest.approx(expected, rel=0.1)


def test_the_temporal_term_is_the_l1_of_the_change_against_the_clean_change():
    g = torch.Generator().manual_seed(10)
    clean_a, clean_b, noise = (torch.rand(2, 1, 16, 16, generator=g) for _ in range(3))
    assert float(temporal_l1(clean_a + 0.3, clean_b + 0.3, clean_a, clean_b)) == pytest.approx(0.0, abs=1e-7)  # a still veil costs nothing
    moved = temporal_l1(clean_a, clean_b + 0.1 * noise, clean_a, clean_b)
    assert float(moved) == pytest.approx(float((0.1 * noise).abs().mean()), rel=1e-5)


def test_a_gan_step_on_frame_pairs_trains_on_both_frames_and_logs_the_temporal_term():
    torch.manual_seed(0)
    gan = DehazeGAN(generator={"backbone": "mobilenet_v2", "decoder_channels": [16, 8, 8, 8, 8], "output": "affine_residual"},
                    disc_width=8, scenarios=("turbid",), temporal_weight=10.0)
    clean, following = torch.rand(2, 1, 32, 32), torch.rand(2, 1, 32, 32)
    batch = {"clean": clean, "degraded": 0.5 * clean + 0.2, "clean_next": following, "degraded_next": 0.5 * following + 0.2,
             "scenario": torch.zeros(2, dtype=torch.long)}
    trainer = L.Trainer(logger=False, enable_progress_bar=False, accelerator="cpu", max_steps=2, enable_checkpointing=False)
    trainer.fit(gan, DataLoader([batch], batch_size=None))
    expected = temporal_l1(0.5 * clean + 0.2, 0.5 * following + 0.2, clean, following)  # near the identity still
    assert float(trainer.callback_metrics["train/temporal"]) == pytest.approx(float(expected), rel=0.2)


def _pose_encoder() -> FlowNetSEncoder:
    torch.manual_seed(1)
    return FlowNetSEncoder((64, 32), [8, 8, 8, 8, 8, 8, 8, 8, 8], [0.0] * 8 + [0.5], out_dim=16)


def test_the_pose_feature_term_is_the_relative_error_of_a_frozen_encoders_features_and_trains_only_the_frames():
    encoder = _pose_encoder()
    term = PoseFeatureLoss(encoder).train()
    assert not encoder.training and not any(p.requires_grad for p in encoder.parameters())  # dropout and BN stay off
    clean_a, clean_b = torch.rand(2, 1, 32, 64), torch.rand(2, 1, 32, 64)
    assert float(term(clean_a, clean_b, clean_a, clean_b)) == 0.0  # the clean pair's features: nothing to learn
    seen_a = (0.6 * clean_a + 0.2).requires_grad_(True)
    value = term(seen_a, clean_b, clean_a, clean_b)
    with torch.no_grad():
        seen, target = encoder(torch.cat([seen_a, clean_b], 1) - 0.5), encoder(torch.cat([clean_a, clean_b], 1) - 0.5)
    assert float(value) == pytest.approx(float((seen - target).square().sum() / target.square().sum()), rel=1e-5)
    value.backward()
    assert seen_a.grad.abs().sum() > 0 and all(p.grad is None for p in encoder.parameters())


def _pose_network() -> DUVIONet:
    """A small random pose network whose reading depends on its frames: at PyTorch's default init the
    biases drown them, so batch norm gets the statistics of random frames, the projection more weight
    and the head no bias."""
    torch.manual_seed(2)
    net = DUVIONet(ModelConfig(encoder_channels=[8] * 9, encoder_dropout=[0.5] * 9, visual_dim=16, inertial_channels=[8, 8, 8],
                               inertial_dim=8, lstm_hidden=16, head_hidden=8, head_dropout=0.5, derotate=True, gyro_prior=True), (64, 32))
    net.set_camera([1.0, 1.0, 0.5, 0.5])
    for norm in net.visual.modules():
        if isinstance(norm, torch.nn.BatchNorm2d):
            norm.momentum = None
    with torch.no_grad():
        net.visual.train()(torch.rand(16, 2, 32, 64) - 0.5)
        net.visual.project.weight.mul_(30.0)
        net.visual.project.bias.zero_()
        net.head[-1].bias.zero_()
    return net


def test_the_pose_read_term_is_the_relative_error_of_the_translation_a_frozen_network_reads_with_its_vision():
    net = _pose_network()
    term = PoseReadLoss(net).train()
    assert not net.training and not any(p.requires_grad for p in net.parameters())
    clean_a, clean_b = torch.rand(3, 1, 32, 64), torch.rand(3, 1, 32, 64)
    assert float(term(clean_a, clean_b, clean_a, clean_b)) == pytest.approx(0.0, abs=1e-10)  # the last bits differ between CPUs' kernels
    seen_a = (0.6 * clean_a + 0.2).requires_grad_(True)
    value = term(seen_a, clean_b, clean_a, clean_b)
    with torch.no_grad():  # the network's own forward over a two-frame window, an IMU of noise: vision masks it out
        imu, still = torch.randn(3, 1, net.config.imu_window, 6), torch.zeros(3, 1, 3)
        seen = net(torch.stack([seen_a, clean_b], 1), imu, modality="vision", gyro_rotation=still)[0][:, 0, :3]
        target = net(torch.stack([clean_a, clean_b], 1), imu, modality="vision", gyro_rotation=still)[0][:, 0, :3]
    assert float(value) == pytest.approx(float((seen - target).square().sum() / target.square().sum()), rel=1e-5)
    assert torch.equal(term.read(clean_a, clean_b), term.read(clean_a, clean_b))  # dropout stays off
    value.backward()
    assert seen_a.grad.abs().sum() > 0 and all(p.grad is None for p in net.parameters())


def test_a_gan_step_with_the_pose_feature_term_logs_it_and_refuses_to_train_without_the_encoder():
    generator = {"backbone": "mobilenet_v2", "decoder_channels": [16, 8, 8, 8, 8], "output": "affine_residual"}
    clean, following = torch.rand(2, 1, 32, 64), torch.rand(2, 1, 32, 64)
    batch = {"clean": clean, "degraded": 0.5 * clean + 0.2, "clean_next": following, "degraded_next": 0.5 * following + 0.2,
             "scenario": torch.zeros(2, dtype=torch.long)}

    def fit(gan: DehazeGAN) -> L.Trainer:
        trainer = L.Trainer(logger=False, enable_progress_bar=False, accelerator="cpu", max_steps=2, enable_checkpointing=False)
        trainer.fit(gan, DataLoader([batch], batch_size=None))
        return trainer

    gan = DehazeGAN(generator=generator, disc_width=8, scenarios=("turbid",), pose_feature_weight=1.0)
    with pytest.raises(ValueError, match="pose_feature_weight"):
        fit(gan)
    gan.set_pose_network(_pose_network())
    assert gan.pose_read is None  # its weight is 0
    frozen_weights = {k: v.clone() for k, v in gan.pose_features.state_dict().items()}
    logged = float(fit(gan).callback_metrics["train/pose_features"])
    expected = PoseFeatureLoss(_pose_network().visual)(batch["degraded"], batch["degraded_next"], clean, following)  # near the identity still
    assert logged == pytest.approx(float(expected), rel=0.2) and logged > 0
    for key, value in gan.pose_features.state_dict().items():
        torch.testing.assert_close(value, frozen_weights[key])  # the pose network is not trained, its BN statistics neither

    reading = DehazeGAN(generator=generator, disc_width=8, scenarios=("turbid",), pose_read_weight=1.0)
    with pytest.raises(ValueError, match="pose_read_weight"):
        fit(reading)
    reading.set_pose_network(_pose_network())
    metrics = fit(reading).callback_metrics
    expected = PoseReadLoss(_pose_network())(batch["degraded"], batch["degraded_next"], clean, following)
    assert "train/pose_features" not in metrics and float(metrics["train/pose_read"]) == pytest.approx(float(expected), rel=0.2)

    both_ways = DehazeGAN(generator=generator, disc_width=8, scenarios=("turbid",), pose_read_weight=1.0, pose_both_ways=True)
    both_ways.set_pose_network(_pose_network())
    logged = float(fit(both_ways).callback_metrics["train/pose_read"])
    seen, clean_pairs = (torch.cat([batch["degraded"], batch["degraded_next"]]), torch.cat([clean, following]))
    expected = PoseReadLoss(_pose_network())(*pose_pairs(seen, True), *pose_pairs(clean_pairs, True))
    assert logged == pytest.approx(float(expected), rel=0.2)


def test_pose_pairs_read_each_pair_forward_and_with_both_ways_reversed_too():
    frames = torch.arange(4.0).view(4, 1, 1, 1)  # firsts 0, 1; seconds 2, 3
    first, second = pose_pairs(frames, False)
    assert first.flatten().tolist() == [0, 1] and second.flatten().tolist() == [2, 3]
    first, second = pose_pairs(frames, True)
    assert first.flatten().tolist() == [0, 1, 2, 3] and second.flatten().tolist() == [2, 3, 0, 1]


def test_log_mse_is_the_mean_log_error_of_each_image_and_guards_clean_images_hardest():
    clean = torch.full((2, 1, 8, 8), 0.5)
    output = clean + torch.tensor([0.01, 0.1]).view(2, 1, 1, 1)  # MSE 1e-4 and 1e-2
    output.requires_grad_(True)
    value = log_mse(output, clean)
    expected = (math.log(1e-4 + LOG_MSE_FLOOR) + math.log(1e-2 + LOG_MSE_FLOOR)) / 2
    assert value.item() == pytest.approx(expected, rel=1e-5)
    value.backward()
    nearly_clean, murky = output.grad[0, 0, 0, 0].item(), output.grad[1, 0, 0, 0].item()
    assert nearly_clean / murky == pytest.approx((0.01 / (1e-4 + LOG_MSE_FLOOR)) / (0.1 / (1e-2 + LOG_MSE_FLOOR)), rel=1e-4)
    assert nearly_clean > 5 * murky  # ten times less error, five times the pull (the floor caps it at 40 dB)


def test_validation_metrics_are_computed_in_float32_under_bf16_autocast():
    torch.manual_seed(0)
    gan = DehazeGAN(generator={"backbone": "mobilenet_v2", "decoder_channels": [32, 16, 16, 8, 8], "output": "affine"},
                    disc_width=8, scenarios=("original",), log_mse_weight=10.0)
    clean = torch.rand(4, 1, 64, 64)
    degraded = 0.9 * clean + 0.05  # the untrained dehazer returns it unchanged
    batches = [{"degraded": degraded, "clean": clean, "scenario": torch.zeros(4, dtype=torch.long)}]
    trainer = L.Trainer(logger=False, enable_progress_bar=False, accelerator="cpu", precision="bf16-mixed")
    trainer.validate(gan, DataLoader(batches, batch_size=None), verbose=False)
    reference = image_metrics()
    reference.update(degraded * 255, clean * 255)
    for key, value in reference.compute().items():
        assert float(trainer.callback_metrics[f"val/original/{key}"]) == pytest.approx(float(value), rel=1e-5), key


def test_validation_logs_the_gain_over_the_untouched_input_and_the_worst_scenarios_harm():
    torch.manual_seed(0)
    gan = DehazeGAN(generator={"backbone": "mobilenet_v2", "decoder_channels": [32, 16, 16, 8, 8], "output": "affine"},
                    disc_width=8, scenarios=("original", "distortion", "turbid"))
    with torch.no_grad():
        gan.generator.head.bias.copy_(torch.tensor([0.0, 0.02]))  # the dehazer adds 0.02 everywhere
    clean = 0.1 + 0.5 * torch.rand(6, 1, 32, 32)  # no clamping at 0 or 1
    offsets = torch.tensor([0.0, 0.0, 0.01, 0.01, 0.05, 0.05]).view(6, 1, 1, 1)  # original, distortion, turbid
    degraded = clean - offsets
    scenario = torch.tensor([0, 0, 1, 1, 2, 2])
    trainer = L.Trainer(logger=False, enable_progress_bar=False, accelerator="cpu")
    trainer.validate(gan, DataLoader([{"degraded": degraded, "clean": clean, "scenario": scenario}], batch_size=None), verbose=False)
    logged = trainer.callback_metrics
    psnr = lambda error: 10 * math.log10(1 / error**2)  # noqa: E731  a constant error on [0, 1] frames
    assert float(logged["val/distortion/gain_db"]) == pytest.approx(psnr(0.01) - psnr(0.01), abs=1e-3)  # 0.01 over, 0.01 under
    assert float(logged["val/turbid/gain_db"]) == pytest.approx(psnr(0.03) - psnr(0.05), rel=1e-4)
    assert "val/original/gain_db" not in logged  # the untouched clean frame has no finite PSNR
    assert float(logged["val/harm_db"]) == pytest.approx(-min(0.0, psnr(0.03) - psnr(0.05)), abs=1e-3)


def test_a_cosine_schedule_takes_both_learning_rates_to_their_floor_over_the_run():
    torch.manual_seed(0)
    gan = DehazeGAN(generator={"backbone": "mobilenet_v2", "decoder_channels": [16, 8, 8, 8, 8]}, disc_width=8,
                    lr=1e-3, schedule="cosine", final_lr_ratio=0.1)
    clean = torch.rand(2, 1, 32, 32)
    batches = [{"degraded": clean * 0.5 + 0.3, "clean": clean}] * 4
    trainer = L.Trainer(max_epochs=1, logger=False, enable_checkpointing=False, enable_progress_bar=False, accelerator="cpu")
    trainer.fit(gan, train_dataloaders=DataLoader(batches, batch_size=None))
    assert [o.param_groups[0]["lr"] for o in gan.optimizers()] == pytest.approx([1e-4, 1e-4])  # cos(pi): the floor
    assert DehazeGAN(generator={"backbone": "mobilenet_v2"}).configure_optimizers()[0].param_groups[0]["lr"] == 2e-4  # constant
    with pytest.raises(ValueError, match="unknown schedule 'linear'"):
        DehazeGAN(generator={"backbone": "mobilenet_v2"}, schedule="linear")


@pytest.mark.parametrize("weight", [0.0, 0.25])
def test_the_generator_loss_weighs_its_terms_as_configured(weight):
    torch.manual_seed(0)
    gan = DehazeGAN(generator={"backbone": "mobilenet_v2", "decoder_channels": [16, 8, 8, 8, 8], "output": "affine"}, disc_width=8,
                    adversarial_weight=weight, l1_weight=50.0, log_mse_weight=2.0)
    clean = torch.rand(2, 1, 32, 32)
    degraded = clean * 0.5 + 0.3
    trainer = L.Trainer(max_steps=2, logger=False, enable_checkpointing=False, enable_progress_bar=False, accelerator="cpu")
    trainer.fit(gan, train_dataloaders=DataLoader([{"degraded": degraded, "clean": clean}], batch_size=None))
    logged = trainer.callback_metrics
    expected = weight * logged["train/adversarial"] + 50.0 * logged["train/l1"] + 2.0 * log_mse(degraded, clean)  # untrained: the identity
    assert float(logged["train/loss_g"]) == pytest.approx(float(expected), rel=1e-5)


@pytest.mark.parametrize("conditional", [True, False])
def test_the_discriminator_loss_is_pix2pixs_on_the_clean_and_the_generated_frame(conditional):
    """loss_d = (BCE(D(clean), 1) + BCE(D(G(degraded)), 0)) / 2 with the discriminator before its step; a
    conditional discriminator also sees the degraded frame, an unconditional one only the judged frame."""
    import copy

    torch.manual_seed(0)
    gan = DehazeGAN(generator={"backbone": "mobilenet_v2", "decoder_channels": [16, 8, 8, 8, 8], "output": "affine"}, disc_width=8,
                    conditional=conditional)
    judge = copy.deepcopy(gan.discriminator).train()
    clean = torch.rand(2, 1, 64, 64)
    degraded = clean * 0.5 + 0.3
    trainer = L.Trainer(max_steps=2, logger=False, enable_checkpointing=False, enable_progress_bar=False, accelerator="cpu")
    trainer.fit(gan, train_dataloaders=DataLoader([{"degraded": degraded, "clean": clean}], batch_size=None))
    with torch.no_grad():  # untrained, the generator returns the degraded frame
        real, fake = judge(clean, degraded), judge(degraded, degraded)
        expected = 0.5 * (F.softplus(-real).mean() + F.softplus(fake).mean())
        other = judge(clean, torch.zeros_like(degraded))
    assert float(trainer.callback_metrics["train/loss_d"]) == pytest.approx(float(expected), rel=1e-5)
    assert judge.net[0].in_channels == (2 if conditional else 1)
    assert torch.equal(other, real) != conditional  # only a conditional discriminator depends on the degraded frame
