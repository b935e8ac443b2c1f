"""DehazeGAN: the generator and a PatchGAN discriminator trained adversarially (manual optimisation).

Generator loss: ``adversarial_weight`` * adversarial + ``l1_weight`` * L1 + ``log_mse_weight`` * the mean over images of
log(MSE) (+ optional perceptual term) + ``temporal_weight`` * the L1 between the dehazed and the
clean change from each frame to the next (batches with ``degraded_next``) + ``pose_feature_weight`` *
the error of a frozen pose network's visual features on the dehazed pair against the clean pair's
(:class:`PoseFeatureLoss`) + ``pose_read_weight`` * the error of the translation that network reads
from the dehazed pair against the clean pair's (:class:`PoseReadLoss`) + ``snow_weight`` * the squared
error of the generator's flake layer (``affine_snow``, ``flakes``) against the marine snow's share of each frame,
relative to that share (batches with ``snow``); discriminator loss: BCE-with-logits on real and
generated pairs. With two optimisers stepped per batch, Lightning's ``global_step`` counts both (it
advances by two per batch).
"""

from __future__ import annotations

import lightning as L
import torch
import torch.nn.functional as F
from lightning.pytorch.loggers import TensorBoardLogger
from omegaconf import OmegaConf
from torch import Tensor, nn
from torchmetrics.image import PeakSignalNoiseRatio

from duvio.config import DehazeTrainConfig
from duvio.data.transforms import frame_sizes
from duvio.image_metrics import PIXEL_RANGE, image_metrics
from duvio.models.backbones import create_backbone
from duvio.models.dehazer import FLAKE_OUTPUTS, DehazeGenerator, PatchDiscriminator, frozen
from duvio.models.vio import PIXEL_OFFSET
from duvio.tasks.schedule import check_schedule, cosine_schedules
from duvio.visualization import restoration_grid

LOG_MSE_FLOOR = 1e-4
"""Added to each image's MSE before the log (40 dB): past it a frame is left alone enough (the
no-harm floor is 35 dB), so the loss turns to the murky frames."""


SNOW_FLOOR = 0.01
"""The snow term counts a batch as holding at least this share of snow on every pixel (in [0, 1] units)."""


def log_mse(output: Tensor, target: Tensor) -> Tensor:
    """Mean over images of log(MSE + :data:`LOG_MSE_FLOOR`), in float32.

    Shape:
        output, target: (B, C, H, W) in [0, 1] -> a scalar.
    """
    mse = (output.float() - target.float()).square().flatten(1).mean(1)
    return (mse + LOG_MSE_FLOOR).log().mean()


def temporal_l1(first: Tensor, second: Tensor, clean_first: Tensor, clean_second: Tensor) -> Tensor:
    """L1 between the change from ``first`` to ``second`` and the clean frames' change, in float32.

    The synthetic frames of a pair are aligned (one camera, one medium), so the clean change is what
    the camera's motion made; a dehazer that adds noise or a veil that moves changes it.

    Shape:
        four (B, C, H, W) tensors -> a scalar.
    """
    return F.l1_loss((second - first).float(), (clean_second - clean_first).float())


class PerceptualLoss(nn.Module):
    """L1 between VGG-16 features (strides 2 to 8) of two grayscale images, with ImageNet weights.

    Args:
        weights_path: a local torchvision VGG-16 state dict (the term means nothing with random weights).
    """

    def __init__(self, weights_path: str) -> None:
        super().__init__()
        self.features = create_backbone("vgg16", 1, weights_path=weights_path)
        self.features.stages = self.features.stages[:3]
        for parameter in self.parameters():
            parameter.requires_grad_(False)
        self.eval()

    def train(self, mode: bool = True) -> PerceptualLoss:
        return super().train(False)

    def forward(self, output: Tensor, target: Tensor) -> Tensor:
        return sum(F.l1_loss(a, b) for a, b in zip(self.features(output), self.features(target)))


def relative_error(seen: Tensor, target: Tensor) -> Tensor:
    """``|seen - target|^2 / |target|^2`` over the whole batch (0: the target; 1: as far from it as it is from zero)."""
    return (seen.float() - target.float()).square().sum() / target.float().square().sum().clamp_min(1e-12)


def pose_pairs(frames: Tensor, both_ways: bool) -> tuple[Tensor, Tensor]:
    """The first and second frames of a batch of pairs stacked as ``cat([firsts, seconds])``; ``both_ways``
    adds each pair reversed, so that the pairs' motions cancel and a constant shift of what the pose
    network reads (a bias) cannot pay off for a dehazer, which sees one frame at a time.

    Shape: (2B, 1, H, W) -> two (B, 1, H, W), or two (2B, 1, H, W) with ``both_ways``.
    """
    first, second = frames.chunk(2)
    return (torch.cat([first, second]), torch.cat([second, first])) if both_ways else (first, second)


class PoseFeatureLoss(nn.Module):
    """What a pose network reads from a dehazed frame pair against what it reads from the clean pair.

    The relative squared error between the visual features of a frozen (eval-mode) FlowNetS encoder,
    ``|f(dehazed) - f(clean)|^2 / |f(clean)|^2`` over the batch: zero when the dehazer gives the pose network
    the clean pair's features, one when they are as far from the clean ones as those are from zero. The
    pairs are not derotated first (the dehazer's batches carry no gyro), as a derotating network would.

    Args:
        encoder: the pose network's visual encoder (:class:`~duvio.models.vio.FlowNetSEncoder`); held,
            not copied, and frozen.
    """

    def __init__(self, encoder: nn.Module) -> None:
        super().__init__()
        self.encoder = frozen(encoder)

    def train(self, mode: bool = True) -> PoseFeatureLoss:
        return super().train(False)

    def forward(self, first: Tensor, second: Tensor, clean_first: Tensor, clean_second: Tensor) -> Tensor:
        """Shape: four (B, 1, H, W) frames in [0, 1] -> a scalar."""
        seen = self.encoder(torch.cat([first, second], 1) - PIXEL_OFFSET)
        with torch.no_grad():
            target = self.encoder(torch.cat([clean_first, clean_second], 1) - PIXEL_OFFSET)
        return relative_error(seen, target)


class PoseReadLoss(nn.Module):
    """The translation a pose network reads from a dehazed frame pair against what it reads from the clean pair.

    The frozen (eval-mode) network reads each pair as a window of two frames, from a zero LSTM state, with
    its vision alone (``modality="vision"``) and no rotation to derotate by (the dehazer's batches carry
    no IMU); the term is :func:`relative_error` of the three translations over the batch. Unlike
    :class:`PoseFeatureLoss` it weighs each feature by what the head makes of it: a dehazer that makes the
    network read less motion (a lower gain) or motion in one direction (a bias) pays for it directly.

    Args:
        net: the pose network (:class:`~duvio.models.vio.DUVIONet`); held, not copied, and frozen.
    """

    def __init__(self, net: nn.Module) -> None:
        super().__init__()
        self.net = frozen(net)

    def train(self, mode: bool = True) -> PoseReadLoss:
        return super().train(False)

    def read(self, first: Tensor, second: Tensor) -> Tensor:
        """Shape: two (B, 1, H, W) frames in [0, 1] -> (B, 3) translations in the camera frame."""
        b = first.shape[0]
        imu = first.new_zeros(b, 1, self.net.config.imu_window, 6)
        with torch.backends.cudnn.flags(enabled=False):  # cuDNN's LSTM has no backward in eval mode
            motion, _ = self.net(torch.stack([first, second], 1), imu, modality="vision", gyro_rotation=first.new_zeros(b, 1, 3))
        return motion[:, 0, :3]

    def forward(self, first: Tensor, second: Tensor, clean_first: Tensor, clean_second: Tensor) -> Tensor:
        """Shape: four (B, 1, H, W) frames in [0, 1] -> a scalar."""
        with torch.no_grad():
            target = self.read(clean_first, clean_second)
        return relative_error(self.read(first, second), target)


class DehazeGAN(L.LightningModule):
    """The dehazer and its adversarial training.

    Args:
        generator: :class:`~duvio.models.dehazer.DehazeGenerator` arguments (the spec stored in dehazer files).
        conditional: the discriminator also sees the degraded input.
        disc_width: channels of the discriminator's first layer.
        adversarial_weight: weight of the generator's adversarial term (pix2pix: 1). Lower trades
            realism for fidelity: an adversarial loss pulls the output towards plausible texture,
            away from the clean frame's pixels (PSNR).
        l1_weight: weight of the L1 term (pix2pix: 100).
        log_mse_weight: weight of the mean per-image log(MSE) (a PSNR loss: each frame's error counts
            relative to its size, so a small harm to a clean frame costs as much as a large one to a murky frame).
        perceptual_weight: weight of the perceptual term (0: off).
        perceptual_weights_path: local VGG-16 weights for the perceptual term.
        temporal_weight: weight of the temporal term (0: off; it needs batches with the next frames).
        pose_feature_weight: weight of the pose-feature term (0: off; it needs :meth:`set_pose_network`
            before training and batches with the next frames).
        pose_read_weight: weight of the pose-read term (the same needs).
        pose_both_ways: the pose terms also read each pair reversed (:func:`pose_pairs`).
        snow_weight: weight of the snow term (0: off; it needs a generator with a flake layer and batches with ``snow``;
            the pose terms' scale: 1 is a layer that finds no flake).
        lr: Adam learning rate of both networks.
        betas: Adam betas.
        schedule: ``constant`` or ``cosine`` (both learning rates, per batch, down to ``lr * final_lr_ratio``).
        final_lr_ratio: end of the cosine schedule, relative to ``lr``.
        scenarios: names of the scenarios in the batches' ``scenario`` index (for per-scenario metrics).
        frames: ``{"image_size", "cache_size"}`` of the training data, recorded in the dehazer file.
    """

    def __init__(
        self,
        generator: dict,
        conditional: bool = True,
        disc_width: int = 64,
        adversarial_weight: float = 1.0,
        l1_weight: float = 100.0,
        log_mse_weight: float = 0.0,
        perceptual_weight: float = 0.0,
        perceptual_weights_path: str | None = None,
        temporal_weight: float = 0.0,
        pose_feature_weight: float = 0.0,
        pose_read_weight: float = 0.0,
        pose_both_ways: bool = False,
        snow_weight: float = 0.0,
        lr: float = 2e-4,
        betas: tuple[float, float] = (0.5, 0.999),
        schedule: str = "constant",
        final_lr_ratio: float = 0.01,
        scenarios: tuple[str, ...] = ("distortion", "turbid"),
        frames: dict | None = None,
    ) -> None:
        super().__init__()
        check_schedule(schedule)
        self.save_hyperparameters()
        self.automatic_optimization = False
        self.generator = DehazeGenerator(**generator)
        if snow_weight > 0 and self.generator.output not in FLAKE_OUTPUTS:
            raise ValueError(f"dehazer.snow_weight > 0 needs a dehazer.output with a flake layer ({', '.join(FLAKE_OUTPUTS)}), "
                             f"not {self.generator.output!r}")
        self.discriminator = PatchDiscriminator(generator.get("in_channels", 1), conditional, disc_width)
        if perceptual_weight > 0 and not perceptual_weights_path:
            raise ValueError(
                "dehazer.perceptual_weight > 0 needs dehazer.perceptual_weights_path (a local torchvision VGG-16 "
                "state dict, vgg16-397923af.pth): with random weights the perceptual term means nothing"
            )
        self.perceptual = PerceptualLoss(weights_path=perceptual_weights_path) if perceptual_weight > 0 else None
        self.pose_features: PoseFeatureLoss | None = None
        self.pose_read: PoseReadLoss | None = None
        self.metrics = nn.ModuleDict({name: image_metrics() for name in scenarios})
        self.untouched = nn.ModuleDict({name: PeakSignalNoiseRatio(data_range=PIXEL_RANGE) for name in scenarios})

    @classmethod
    def from_config(cls, cfg: DehazeTrainConfig) -> DehazeGAN:
        """The GAN of a ``duvio-train-dehazer`` config: the generator's part of ``dehazer`` as its spec,
        the rest (losses, optimiser) as they are."""
        d = OmegaConf.to_container(cfg.dehazer, resolve=True)
        backbone = d.pop("backbone")
        generator = {"backbone": backbone["name"], "in_channels": 1, "pretrained": backbone["pretrained"],
                     "weights_path": backbone["weights_path"], "decoder_channels": d.pop("decoder_channels"), "output": d.pop("output"),
                     "previous_frame": d.pop("previous_frame")}
        d.pop("snow_noise")  # what the batches' snow share counts: the data module's setting
        return cls(generator=generator, frames=frame_sizes(cfg.data), scenarios=tuple(cfg.scenarios), **{**d, "betas": tuple(d["betas"])})

    def set_pose_network(self, net: nn.Module) -> None:
        """The pose network (:class:`~duvio.models.vio.DUVIONet`, frozen) that the pose terms train the dehazer for."""
        self.pose_features = PoseFeatureLoss(net.visual) if self.hparams.pose_feature_weight > 0 else None
        self.pose_read = PoseReadLoss(net) if self.hparams.pose_read_weight > 0 else None

    def _pose_terms(self) -> list[tuple[str, str, nn.Module | None]]:
        """(weight key, logged name, term) of the pose terms that are on."""
        terms = (("pose_feature_weight", "pose_features", self.pose_features), ("pose_read_weight", "pose_read", self.pose_read))
        return [entry for entry in terms if self.hparams[entry[0]] > 0]

    def on_fit_start(self) -> None:
        for key, _, term in self._pose_terms():
            if term is None:
                raise ValueError(f"dehazer.{key} > 0 needs the pose network (zero_shot.checkpoint)")

    def forward(self, degraded: Tensor) -> Tensor:
        return self.generator(degraded)

    def _restore_pairs(self, batch: dict) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        """(degraded, clean, restored, maps) of a batch: its frames, then with ``degraded_next`` its next
        frames, concatenated (each half (B, 1, H, W); the generator's maps likewise). A generator that reads
        the previous frame restores a first frame as its own predecessor and a next frame with the first before it."""
        degraded, clean, previous = batch["degraded"], batch["clean"], None
        if "degraded_next" in batch:
            degraded, clean = torch.cat([degraded, batch["degraded_next"]]), torch.cat([clean, batch["clean_next"]])
            previous = torch.cat([batch["degraded"], batch["degraded"]]) if self.generator.previous_frame else None
        maps = self.generator.maps(degraded, previous)
        return degraded, clean, self.generator.restore(degraded, maps), maps

    def _snow_term(self, batch: dict, maps: Tensor) -> Tensor:
        """The flake layer's squared error against the snow's share of the batch's frames (then its next frames),
        over the share's own square plus :data:`SNOW_FLOOR` squared per pixel: about 1 for a layer that finds no
        flake in a snowy batch.

        The snow covers a few pixels, so a per-pixel L1 is paid best by a layer that finds none; over the
        batch's snow, finding the flakes is what pays. The floor keeps a batch of faint snow (or none) from
        dividing by nearly nothing, whose spikes would stall Adam."""
        share = (torch.cat([batch["snow"], batch["snow_next"]]) if "snow_next" in batch else batch["snow"]).float()
        error = (self.generator.flakes(maps).float() - share).square().sum()
        return error / (share.square().sum() + SNOW_FLOOR**2 * share.numel())

    def _adversarial(self, logits: Tensor, real: bool) -> Tensor:
        return F.binary_cross_entropy_with_logits(logits, torch.full_like(logits, 1.0 if real else 0.0))

    def training_step(self, batch: dict, batch_idx: int) -> None:
        pairs = "degraded_next" in batch  # the next frames are training pairs too
        degraded, clean, fake, maps = self._restore_pairs(batch)
        opt_g, opt_d = self.optimizers()

        self.toggle_optimizer(opt_d)
        loss_d = 0.5 * (
            self._adversarial(self.discriminator(clean, degraded), True)
            + self._adversarial(self.discriminator(fake.detach(), degraded), False)
        )
        opt_d.zero_grad()
        self.manual_backward(loss_d)
        opt_d.step()
        self.untoggle_optimizer(opt_d)

        self.toggle_optimizer(opt_g)
        adversarial = self._adversarial(self.discriminator(fake, degraded), True)
        l1 = F.l1_loss(fake, clean)
        loss_g = self.hparams.adversarial_weight * adversarial + self.hparams.l1_weight * l1
        if self.hparams.log_mse_weight > 0:
            loss_g = loss_g + self.hparams.log_mse_weight * log_mse(fake, clean)
        if self.perceptual is not None:
            loss_g = loss_g + self.hparams.perceptual_weight * self.perceptual(fake, clean)
        temporal = temporal_l1(*fake.chunk(2), *clean.chunk(2)) if pairs else None
        if temporal is not None and self.hparams.temporal_weight > 0:
            loss_g = loss_g + self.hparams.temporal_weight * temporal
        snow = self._snow_term(batch, maps) if self.hparams.snow_weight > 0 else None
        if snow is not None:
            loss_g = loss_g + self.hparams.snow_weight * snow
        pose_terms = {}
        for key, name, term in self._pose_terms() if pairs else ():
            pose_terms[name] = term(*pose_pairs(fake, self.hparams.pose_both_ways), *pose_pairs(clean, self.hparams.pose_both_ways))
            loss_g = loss_g + self.hparams[key] * pose_terms[name]
        opt_g.zero_grad()
        self.manual_backward(loss_g)
        opt_g.step()
        self.untoggle_optimizer(opt_g)
        if self.hparams.schedule == "cosine":
            for schedule in self.lr_schedulers():
                schedule.step()

        size = degraded.shape[0]
        logged = {"train/loss_g": loss_g, "train/loss_d": loss_d, "train/l1": l1, "train/adversarial": adversarial}
        if temporal is not None:
            logged["train/temporal"] = temporal
        if snow is not None:
            logged["train/snow"] = snow
        logged.update({f"train/{name}": value for name, value in pose_terms.items()})
        self.log_dict(logged, prog_bar=True, batch_size=size)

    def validation_step(self, batch: dict, batch_idx: int) -> None:
        restored = self.generator(batch["degraded"])
        self.log("val/l1", F.l1_loss(restored, batch["clean"]), batch_size=len(restored), prog_bar=True, sync_dist=True)
        with torch.autocast(restored.device.type, enabled=False):  # SSIM in bf16 came out above 1
            for index, name in enumerate(self.hparams.scenarios):
                members = batch["scenario"] == index
                if members.any():
                    clean = batch["clean"][members].float() * PIXEL_RANGE
                    self.metrics[name].update(restored[members].float() * PIXEL_RANGE, clean)
                    self.untouched[name].update(batch["degraded"][members].float() * PIXEL_RANGE, clean)
        if batch_idx == 0:
            grid = restoration_grid([batch["degraded"], restored, batch["clean"]])
            for logger in self.loggers:
                if isinstance(logger, TensorBoardLogger):
                    logger.experiment.add_image("dehazer/degraded_dehazed_clean", grid, self.global_step)

    def on_validation_epoch_end(self) -> None:
        """Logs each scenario's metrics and ``val/<scenario>/gain_db``, the PSNR gained over the untouched input
        (where that is finite: not on clean frames), and ``val/harm_db``, the worst scenario's loss (negative: gains everywhere)."""
        gains = []
        for name, collection in self.metrics.items():
            if collection["psnr"].update_count:
                values = collection.compute()
                self.log_dict({f"val/{name}/{k}": v for k, v in values.items()}, sync_dist=True)
                untouched = self.untouched[name].compute()
                if torch.isfinite(untouched):
                    gains.append(values["psnr"] - untouched)
                    self.log(f"val/{name}/gain_db", gains[-1], sync_dist=True)
            collection.reset()
            self.untouched[name].reset()
        if gains:
            self.log("val/harm_db", -torch.stack(gains).min(), sync_dist=True)

    def configure_optimizers(self):
        betas = tuple(self.hparams.betas)
        optimizers = [torch.optim.Adam(net.parameters(), lr=self.hparams.lr, betas=betas) for net in (self.generator, self.discriminator)]
        if self.hparams.schedule == "constant":
            return optimizers
        steps = int(self.trainer.estimated_stepping_batches)
        return optimizers, cosine_schedules(optimizers, steps, self.hparams.final_lr_ratio)
