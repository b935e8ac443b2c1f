"""Dehazer checkpoints: the generator that the pose pipeline puts, frozen, in front of its encoder.

A dehazer file is a ``torch.save`` dict ``{"format": DEHAZER_FORMAT, "spec": {"name": ..., **kwargs},
"state_dict": ...}``; :func:`build_dehazer` rebuilds the architecture from the spec through a registry.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from duvio.errors import atomic_path, read_torch_file
from duvio.models.backbones import create_backbone

DEHAZER_FORMAT = "duvio-dehazer-1"


class IdentityDehazer(nn.Module):
    """Returns frames unchanged (the "no dehazer" stand-in with the dehazer interface)."""

    def forward(self, frames: Tensor) -> Tensor:
        """(N, C, H, W) in [0, 1] -> the same."""
        return frames


PAD_MULTIPLE = 32
GENERATOR_OUTPUTS = ("affine", "affine_residual", "affine_snow", "flakes", "residual", "sigmoid")
MAP_OUTPUTS = ("affine", "affine_residual", "affine_snow", "flakes", "residual")
"""Outputs whose maps act on the input: they start at the identity and are computed at the training size."""
MAP_COUNTS = {"affine": 2, "affine_residual": 3, "affine_snow": 4, "flakes": 1, "residual": 1, "sigmoid": 1}
"""Maps per image channel the head gives for each output."""
FLAKE_OUTPUTS = ("affine_snow", "flakes")
"""Outputs with a flake layer (:meth:`DehazeGenerator.flakes`), which ``dehazer.snow_weight`` holds to the marine snow."""
NOISE_BOUND = 0.2
"""The largest noise ``affine_residual`` removes before its gain, in [0, 1] units of the input."""


def _block(in_channels: int, out_channels: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(in_channels, out_channels, 3, padding=1, bias=False), nn.BatchNorm2d(out_channels), nn.ReLU(inplace=True)
    )


class DehazeGenerator(nn.Module):
    """Encoder-decoder with skip connections: a backbone pyramid, then transposed convolutions.

    Each decoder stage doubles the size with a ConvTranspose2d, concatenates the encoder map of that
    scale and convolves; the last stage also sees the input image. Inputs of any size are padded
    (reflect) to a multiple of 32 and the output is cropped back; the output is in [0, 1].

    ``output`` says what the head's maps do to the input (then clamped to [0, 1]):

    - ``"affine"``: a per-pixel gain (as its logarithm) and offset, ``exp(g) * x + b``: the inverse of
      the underwater formation model ``x = J t + B (1 - t)``, whose ``1 / t`` restores attenuated detail;
    - ``"affine_residual"``: the same, with the noise it predicts removed before the gain,
      ``exp(g) * (x - n) + b`` with ``n = NOISE_BOUND * tanh(r)``: a gain alone amplifies the noise
      on the pixels it lifts, so this head can denoise where ``affine`` cannot;
    - ``"affine_snow"``: ``affine_residual`` with a flake layer ``f`` (unbounded) also removed before the gain,
      ``exp(g) * (x - n - f) + b``: a map that training can hold to the marine snow's share of each frame
      (``dehazer.snow_weight``), which neither a gain nor a bounded noise estimate can take out;
    - ``"flakes"``: the flake layer alone, ``x - f``: a marine-snow remover that leaves the medium as it is;
    - ``"residual"``: an offset only, ``x + b``;
    - ``"sigmoid"``: the output painted from scratch (pix2pix; files written before the option have no key and mean it).

    The affine and residual heads start at zero, so an untrained generator is the identity and
    training only moves it where that pays.

    With ``previous_frame`` the encoder also reads the frame before each frame (stacked as channels,
    the previous one first; the maps still act on the frame itself): within one body of water the
    veil and the density map stay while the noise is drawn anew and the scene and marine snow move,
    which one frame cannot tell apart. A frame with no predecessor stands for its own.

    Args:
        backbone: a name of :data:`duvio.models.backbones.BACKBONES`.
        in_channels: image channels.
        pretrained: ImageNet weights for the backbone (torchvision).
        weights_path: a local backbone state dict (no network needed).
        decoder_channels: channels of the five decoder stages, coarse to fine.
        output: one of :data:`GENERATOR_OUTPUTS`, as above.
        work_size: (W, H) at which an affine or residual generator computes its maps (the size it
            was trained at); frames of another size are resized to it and the maps resized back and
            applied at full size, so fine detail is kept. ``None``: at the frames' own size.
        previous_frame: also read the frame before each frame (:func:`dehaze_frames` gives it).
    """

    def __init__(
        self,
        backbone: str = "densenet121",
        in_channels: int = 1,
        pretrained: bool = False,
        weights_path: str | None = None,
        decoder_channels: list[int] | tuple[int, ...] = (256, 128, 64, 32, 16),
        output: str = "sigmoid",
        work_size: list[int] | tuple[int, int] | None = None,
        previous_frame: bool = False,
    ) -> None:
        super().__init__()
        self.previous_frame = previous_frame
        read_channels = in_channels * (2 if previous_frame else 1)
        if output not in GENERATOR_OUTPUTS:
            raise ValueError(f"unknown generator output {output!r}; known: {GENERATOR_OUTPUTS}")
        self.output = output
        self.work_size = (int(work_size[0]), int(work_size[1])) if work_size and output in MAP_OUTPUTS else None
        self.encoder = create_backbone(backbone, read_channels, pretrained, weights_path)
        skips = list(self.encoder.channels[:-1])[::-1] + [read_channels]  # strides 16, 8, 4, 2, then the image(s)
        previous = self.encoder.channels[-1]
        self.up = nn.ModuleList()
        self.fuse = nn.ModuleList()
        for out, skip in zip(decoder_channels, skips):
            self.up.append(nn.Sequential(nn.ConvTranspose2d(previous, out, 4, 2, 1), nn.BatchNorm2d(out), nn.ReLU(inplace=True)))
            self.fuse.append(_block(out + skip, out))
            previous = out
        self.head = nn.Conv2d(previous, in_channels * MAP_COUNTS[output], 3, padding=1)
        if output in MAP_OUTPUTS:
            nn.init.zeros_(self.head.weight)
            nn.init.zeros_(self.head.bias)
        self.to(memory_format=torch.channels_last)  # oneDNN's bf16 convolutions: 59 -> 43 ms a 512 x 256 frame (MobileNet-v2)

    def forward(self, images: Tensor, previous: Tensor | None = None) -> Tensor:
        """Restores degraded frames.

        Args:
            images: (B, C, H, W) degraded frames in [0, 1].
            previous: (B, C, H, W) the frame before each, with ``previous_frame`` only (``None``: each
                frame stands for its own predecessor).

        Returns:
            (B, C, H, W) restored frames in [0, 1].
        """
        return self.restore(images, self.maps(images, previous))

    def maps(self, images: Tensor, previous: Tensor | None = None) -> Tensor:
        """The head's maps for ``images`` (arguments as :meth:`forward`), at their size (computed at ``work_size``).

        Shape:
            (B, C, H, W) -> (B, C times the maps per channel of the output (:data:`MAP_COUNTS`), H, W).
        """
        if previous is not None and not self.previous_frame:
            raise ValueError("this dehazer reads one frame at a time (previous_frame=False): pass no previous frame")
        read = torch.cat([images if previous is None else previous, images], 1) if self.previous_frame else images
        size = tuple(images.shape[-2:])
        if self.work_size is not None and size != (self.work_size[1], self.work_size[0]):
            small = F.interpolate(read, size=(self.work_size[1], self.work_size[0]), mode="bilinear", antialias=True, align_corners=False)
            return F.interpolate(self._maps(small), size=size, mode="bilinear", align_corners=False)
        return self._maps(read)

    def flakes(self, maps: Tensor) -> Tensor:
        """The flake layer of :meth:`maps` (outputs :data:`FLAKE_OUTPUTS` only): what the generator takes for marine snow.

        Shape:
            (B, C times the maps per channel, H, W) -> (B, C, H, W).
        """
        if self.output not in FLAKE_OUTPUTS:
            raise ValueError(f"a {self.output!r} generator has no flake layer (outputs {FLAKE_OUTPUTS} have)")
        return maps if self.output == "flakes" else maps.chunk(4, dim=1)[3]

    def _maps(self, images: Tensor) -> Tensor:
        """The head's (B, C times the maps per channel, H, W) output for the frames it reads (C, or 2C with
        ``previous_frame``), of any size (padded to a multiple of 32 and cropped back)."""
        h, w = images.shape[-2:]
        pad_h, pad_w = (-h) % PAD_MULTIPLE, (-w) % PAD_MULTIPLE
        mode = "reflect" if pad_h < h and pad_w < w else "replicate"
        x_in = F.pad(images, (0, pad_w, 0, pad_h), mode=mode) if pad_h or pad_w else images
        features = self.encoder(x_in)
        skips = features[:-1][::-1] + [x_in]
        x = features[-1]
        for up, fuse, skip in zip(self.up, self.fuse, skips):
            x = fuse(torch.cat([up(x), skip], dim=1))
        return self.head(x)[..., :h, :w]

    def restore(self, images: Tensor, maps: Tensor) -> Tensor:
        """Applies :meth:`maps` to ``images`` (B, C, H, W) -> (B, C, H, W) in [0, 1]."""
        if self.output == "sigmoid":
            return torch.sigmoid(maps)
        if self.output == "affine":
            log_gain, offset = maps.chunk(2, dim=1)
            return (images * log_gain.exp() + offset).clamp(0.0, 1.0)
        if self.output == "affine_residual":
            log_gain, offset, noise = maps.chunk(3, dim=1)
            return ((images - NOISE_BOUND * torch.tanh(noise)) * log_gain.exp() + offset).clamp(0.0, 1.0)
        if self.output == "affine_snow":
            log_gain, offset, noise, flakes = maps.chunk(4, dim=1)
            return ((images - NOISE_BOUND * torch.tanh(noise) - flakes) * log_gain.exp() + offset).clamp(0.0, 1.0)
        if self.output == "flakes":
            return (images - maps).clamp(0.0, 1.0)
        return (images + maps).clamp(0.0, 1.0)


def reads_previous_frame(dehazer: nn.Module | Callable) -> bool:
    """Whether a dehazer also reads the frame before each frame (``DehazeGenerator(previous_frame=True)``)."""
    return bool(getattr(dehazer, "previous_frame", False))


def dehaze_frames(dehazer: nn.Module | Callable, frames: Tensor, previous: Tensor | None = None) -> Tensor:
    """Runs a dehazer over consecutive frames; one that reads the previous frame gets each frame's predecessor.

    Args:
        dehazer: a module or function of (N, C, H, W) frames (and, with ``previous_frame``, their predecessors).
        frames: (B, T, C, H, W) consecutive frames of one body of water.
        previous: (B, C, H, W) the frame before the first (``None``: the first stands for its own).

    Returns:
        (B, T, C, H, W) dehazed frames.
    """
    if not reads_previous_frame(dehazer):
        return dehazer(frames.flatten(0, 1)).view_as(frames)
    first = frames[:, :1] if previous is None else previous[:, None]
    before = torch.cat([first, frames[:, :-1]], 1)
    return dehazer(frames.flatten(0, 1), before.flatten(0, 1)).view_as(frames)


class PatchDiscriminator(nn.Module):
    """PatchGAN: strided 4x4 convolutions, BatchNorm and LeakyReLU(0.2), one logit per patch (70 x 70 field).

    Args:
        in_channels: channels of the judged image.
        conditional: also see the degraded input (pix2pix), concatenated to the judged image.
        width: channels of the first layer (doubled per layer, at most 8x).
    """

    def __init__(self, in_channels: int = 1, conditional: bool = True, width: int = 64) -> None:
        super().__init__()
        self.conditional = conditional
        channels = [in_channels * (2 if conditional else 1), width, 2 * width, 4 * width, 8 * width]
        layers: list[nn.Module] = [nn.Conv2d(channels[0], width, 4, 2, 1), nn.LeakyReLU(0.2, inplace=True)]
        for k, (cin, cout) in enumerate(zip(channels[1:-1], channels[2:])):
            stride = 2 if k < 2 else 1
            layers += [nn.Conv2d(cin, cout, 4, stride, 1, bias=False), nn.BatchNorm2d(cout), nn.LeakyReLU(0.2, inplace=True)]
        layers.append(nn.Conv2d(channels[-1], 1, 4, 1, 1))
        self.net = nn.Sequential(*layers)
        self.to(memory_format=torch.channels_last)

    def forward(self, judged: Tensor, degraded: Tensor | None = None) -> Tensor:
        """(B, C, H, W) image (and its degraded input) -> (B, 1, h, w) real/fake logits."""
        x = torch.cat([judged, degraded], dim=1) if self.conditional else judged
        return self.net(x)


DEHAZERS: dict[str, Callable[..., nn.Module]] = {"identity": IdentityDehazer, "generator": DehazeGenerator}


def build_dehazer(spec: dict) -> nn.Module:
    """Builds a dehazer from ``{"name": ..., **kwargs}``; unknown names fail with the known ones.

    A ``frames`` entry (the image and cache sizes it was trained at) sets an affine or residual
    generator's ``work_size``; other dehazers ignore it.
    """
    kwargs = dict(spec)
    frames = kwargs.pop("frames", None)  # what it was trained on
    name = kwargs.pop("name", None)
    if name == "generator" and kwargs.get("output") in MAP_OUTPUTS and frames:
        kwargs.setdefault("work_size", frames["image_size"])  # the correction is computed at the training size
    if name not in DEHAZERS:
        raise ValueError(f"unknown dehazer {name!r}; known: {sorted(DEHAZERS)}")
    return DEHAZERS[name](**kwargs)


def save_dehazer(path: str | os.PathLike, spec: dict, module: nn.Module) -> None:
    """Writes a dehazer file atomically."""
    with atomic_path(path) as tmp:
        torch.save({"format": DEHAZER_FORMAT, "spec": dict(spec), "state_dict": module.state_dict()}, tmp)


def _prefixed(state: dict, prefix: str) -> dict:
    """The entries of ``state`` under ``prefix``, the prefix taken off."""
    return {k[len(prefix):]: v for k, v in state.items() if k.startswith(prefix)}


def read_dehazer(path: str | os.PathLike) -> tuple[dict, dict]:
    """Reads a dehazer -> (spec, state_dict).

    Args:
        path: a dehazer file, a ``duvio-train-dehazer`` Lightning checkpoint, or a ``duvio-train`` checkpoint of
            DU-VIO (the dehazer in front of its pose network, fine-tuned there when ``dehazer.trainable``).
    """
    path = Path(path).expanduser()
    content = read_torch_file(path, "dehazer checkpoint")
    if isinstance(content, dict) and content.get("format") == DEHAZER_FORMAT:
        return content["spec"], content["state_dict"]
    hparams = content.get("hyper_parameters", {}) if isinstance(content, dict) else {}
    if hparams.get("generator") is not None:
        frames = hparams.get("frames")
        spec = {"name": "generator", **hparams["generator"], **({"frames": frames} if frames else {})}
        return spec, _prefixed(content["state_dict"], "generator.")
    if "dehazer" in hparams and "model" in hparams:  # a duvio-train (pose) checkpoint
        if not hparams["dehazer"]:
            raise ValueError(f"{path}: a U-VIO checkpoint, with no dehazer in front of its pose network")
        return dict(hparams["dehazer"]), _prefixed(content["state_dict"], "dehazer.")
    raise ValueError(
        f"{path}: not a duvio dehazer file (format {DEHAZER_FORMAT!r}), nor a duvio-train-dehazer checkpoint, "
        "nor a DU-VIO duvio-train checkpoint"
    )


def frozen(module: nn.Module) -> nn.Module:
    """Puts a module in eval mode with gradients off."""
    module.eval()
    for parameter in module.parameters():
        parameter.requires_grad_(False)
    return module


def load_dehazer(path: str | os.PathLike) -> tuple[dict, nn.Module]:
    """Loads a dehazer file -> (spec, frozen module in eval mode)."""
    spec, state = read_dehazer(path)
    module = build_dehazer(spec)
    module.load_state_dict(state)
    return spec, frozen(module)
