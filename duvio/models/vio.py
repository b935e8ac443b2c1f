"""The DU-VIO pose network: FlowNetS visual encoder, 1-D conv inertial encoder, fusion
(:mod:`duvio.models.fusion`), LSTM, MLP (SPEC §1)."""

from __future__ import annotations

import os
from pathlib import Path

import torch
from torch import Tensor, nn

from duvio.config import ModelConfig
from duvio.errors import read_torch_file
from duvio.geometry import ROTATION, TRANSLATION
from duvio.models.derotation import derotate
from duvio.models.dropout import ByteDropout
from duvio.models.fusion import build_fusion

FLOWNETS_LAYERS = (
    # name, kernel, stride
    ("conv1", 7, 2),
    ("conv2", 5, 2),
    ("conv3", 5, 2),
    ("conv3_1", 3, 1),
    ("conv4", 3, 2),
    ("conv4_1", 3, 1),
    ("conv5", 3, 2),
    ("conv5_1", 3, 1),
    ("conv6", 3, 2),
)
PIXEL_OFFSET = 0.5
"""Frames in [0, 1] enter the encoder minus this (as in VS-VIO)."""
MODALITIES = ("both", "vision", "inertial")


def _conv_out(size: int, kernel: int, stride: int) -> int:
    return (size + 2 * ((kernel - 1) // 2) - kernel) // stride + 1


class FlowNetSEncoder(nn.Module):
    """FlowNetSimple encoder up to conv6 over two stacked grayscale frames, then one Linear.

    Args:
        image_size: (W, H) of the frames; the Linear is sized for it.
        channels: output channels of the nine layers.
        dropout: dropout after each layer.
        out_dim: feature size.
        in_channels: stacked input channels (2 grayscale frames).
    """

    def __init__(self, image_size: tuple[int, int], channels: list[int], dropout: list[float], out_dim: int, in_channels: int = 2) -> None:
        super().__init__()
        if len(channels) != len(FLOWNETS_LAYERS) or len(dropout) != len(FLOWNETS_LAYERS):
            raise ValueError(f"the FlowNetS encoder has {len(FLOWNETS_LAYERS)} layers: give as many channels and dropouts")
        self.image_size = (int(image_size[0]), int(image_size[1]))
        width, height = self.image_size
        previous = in_channels
        for (name, kernel, stride), out, p in zip(FLOWNETS_LAYERS, channels, dropout):
            layer = nn.Sequential(
                nn.Conv2d(previous, out, kernel, stride, (kernel - 1) // 2, bias=False),
                nn.BatchNorm2d(out),
                nn.LeakyReLU(0.1, inplace=True),
                ByteDropout(p),
            )
            self.add_module(name, layer)
            previous, width, height = out, _conv_out(width, kernel, stride), _conv_out(height, kernel, stride)
        self.feature_shape = (previous, height, width)
        self.project = nn.Linear(previous * height * width, out_dim)

    def forward(self, pairs: Tensor) -> Tensor:
        """(N, 2, H, W) stacked frames (already offset) -> (N, out_dim)."""
        if tuple(pairs.shape[-2:]) != (self.image_size[1], self.image_size[0]):
            raise ValueError(
                f"the visual encoder was built for {self.image_size[0]} x {self.image_size[1]} (W x H) frames, "
                f"got {pairs.shape[-1]} x {pairs.shape[-2]}: evaluate at the data.image_size it was trained at"
            )
        x = pairs
        for name, _, _ in FLOWNETS_LAYERS:
            x = getattr(self, name)(x)
        return self.project(x.flatten(1))


class InertialEncoder(nn.Module):
    """Three Conv1d(k=3) + BatchNorm + LeakyReLU(0.1) layers over the IMU window, then one Linear.

    Args:
        window: readings per frame pair.
        channels: channels of the three layers.
        out_dim: feature size.
    """

    def __init__(self, window: int, channels: list[int], out_dim: int) -> None:
        super().__init__()
        layers, previous = [], 6
        for out in channels:
            layers += [nn.Conv1d(previous, out, 3, padding=1), nn.BatchNorm1d(out), nn.LeakyReLU(0.1, inplace=True)]
            previous = out
        self.window = window
        self.convs = nn.Sequential(*layers)
        self.project = nn.Linear(previous * window, out_dim)

    def forward(self, imu: Tensor) -> Tensor:
        """(N, window, 6) raw IMU -> (N, out_dim)."""
        if imu.shape[-2:] != (self.window, 6):
            raise ValueError(
                f"expected IMU windows of ({self.window}, 6), got {tuple(imu.shape[-2:])}: set model.imu_window to the "
                "IMU's rate over the camera's plus one"
            )
        return self.project(self.convs(imu.transpose(1, 2)).flatten(1))


class DUVIONet(nn.Module):
    """Hybrid CNN-LSTM that regresses the 6-DoF motion of every frame pair.

    With ``config.gyro_prior`` the rotation outputs are a correction added to the gyro-integrated
    rotation of each pair; their weights start at zero, so an untrained network returns the gyro's
    rotation. Without ``config.gyro_correction`` the gyro's rotation is taken as it is wherever the
    IMU is in, and the rotation outputs serve only the windows without it. With ``config.derotate``
    each pair's second frame is turned back by the gyro's rotation before the visual encoder
    (:mod:`duvio.models.derotation`; the camera, a buffer, is the training data's, :meth:`set_camera`).

    Args:
        config: widths and dropout.
        image_size: (W, H) of the frames (the data's).
        frame_channels: channels of each frame (1: grayscale; 2: the raw and the dehazed frame stacked,
            ``dehazer.keep_raw``).
    """

    def __init__(self, config: ModelConfig, image_size: tuple[int, int] | list[int], frame_channels: int = 1) -> None:
        super().__init__()
        self.config = config
        self.frame_channels = frame_channels
        self.visual = FlowNetSEncoder(
            tuple(image_size), list(config.encoder_channels), list(config.encoder_dropout), config.visual_dim,
            in_channels=2 * frame_channels,
        )
        self.inertial = InertialEncoder(config.imu_window, list(config.inertial_channels), config.inertial_dim)
        self.fusion = build_fusion(config.fusion, config.visual_dim + config.inertial_dim)
        self.lstm = nn.LSTM(
            config.visual_dim + config.inertial_dim,
            config.lstm_hidden,
            num_layers=config.lstm_layers,
            dropout=config.lstm_dropout if config.lstm_layers > 1 else 0.0,
            batch_first=True,
        )
        self.head = nn.Sequential(
            nn.Dropout(config.head_dropout),
            nn.Linear(config.lstm_hidden, config.head_hidden),
            nn.LeakyReLU(0.1, inplace=True),
            nn.Linear(config.head_hidden, 6),
        )
        if config.gyro_prior:
            with torch.no_grad():
                self.head[-1].weight[ROTATION].zero_()
                self.head[-1].bias[ROTATION].zero_()
        if config.flownets_checkpoint:
            load_flownets_checkpoint(self.visual, config.flownets_checkpoint)
        if config.derotate:
            self.register_buffer("camera", torch.zeros(4))
        self.set_memory_format(torch.channels_last)

    def set_memory_format(self, memory_format: torch.memory_format) -> None:
        """Lays out the visual encoder's weights and inputs: ``channels_last`` (the default) is what
        oneDNN's bf16 convolutions run fastest on; ``contiguous_format`` is the plain way."""
        self.memory_format = memory_format
        self.visual.to(memory_format=memory_format)

    def set_camera(self, camera: list[float]) -> None:
        """Sets the resolution-free camera ``(fx/W, fy/H, cx/W, cy/H)`` that ``derotate`` warps with."""
        self.camera.copy_(torch.as_tensor(camera, dtype=self.camera.dtype))

    def forward(
        self,
        frames: Tensor,
        imu: Tensor,
        state: tuple[Tensor, Tensor] | None = None,
        modality: str = "both",
        gyro_rotation: Tensor | None = None,
    ) -> tuple[Tensor, tuple[Tensor, Tensor]]:
        """Regresses the relative poses of a window.

        Args:
            frames: (B, T, C, H, W) frames in [0, 1], C = ``frame_channels``.
            imu: (B, T-1, window, 6) raw IMU per frame pair.
            state: LSTM (h, c) carried from the previous window, or ``None``.
            modality: ``both``, or ``vision`` / ``inertial`` to mask the other encoder's features
                (``vision`` masks the gyro prior too, not the derotation).
            gyro_rotation: (B, T-1, 3) gyro-integrated rotations; required with ``config.gyro_prior``
                or ``config.derotate``.

        Returns:
            (B, T-1, 6) relative poses (``tx ty tz rx ry rz``) and the LSTM state after the window.
        """
        if modality not in MODALITIES:
            raise ValueError(f"modality must be one of {MODALITIES}, got {modality!r}")
        visual, inertial = self.encode(frames, imu, gyro_rotation)
        keep_visual, keep_inertial = self.modality_masks(frames.shape[0], modality, visual)
        return self.decode(visual, inertial, keep_visual, keep_inertial, state, gyro_rotation)

    def encode(self, frames: Tensor, imu: Tensor, gyro_rotation: Tensor | None = None) -> tuple[Tensor, Tensor]:
        """The two encoders' features of a window (the arguments as :meth:`forward`'s).

        Shape:
            - frames: (B, T, C, H, W); imu: (B, T-1, window, 6); gyro_rotation: (B, T-1, 3).
            - Output: (B, T-1, V) visual and (B, T-1, I) inertial features.
        """
        b, t = frames.shape[:2]
        if imu.shape[:2] != (b, t - 1):
            raise ValueError(f"{t} frames need {t - 1} IMU windows per item, got IMU of shape {tuple(imu.shape)}")
        needs_gyro = [key for key in ("gyro_prior", "derotate") if getattr(self.config, key)]
        if needs_gyro and (gyro_rotation is None or gyro_rotation.shape != (b, t - 1, 3)):
            shape = None if gyro_rotation is None else tuple(gyro_rotation.shape)
            raise ValueError(f"model.{needs_gyro[0]} needs gyro_rotation of shape {(b, t - 1, 3)}, got {shape}")
        first, second = frames[:, :-1].flatten(0, 1), frames[:, 1:].flatten(0, 1)
        if self.config.derotate:
            if not torch.compiler.is_compiling() and not bool(self.camera.any()):  # exports trace no data checks
                raise ValueError("model.derotate has no camera: train it (duvio-train sets the training data's) or call set_camera")
            second = derotate(second, gyro_rotation.flatten(0, 1), self.camera)
        pairs = torch.cat([first, second], dim=1) - PIXEL_OFFSET
        visual = self.visual(pairs.contiguous(memory_format=self.memory_format)).view(b, t - 1, -1)
        inertial = self.inertial(imu.flatten(0, 1).to(visual.dtype)).view(b, t - 1, -1)
        return visual, inertial

    def decode(
        self,
        visual: Tensor,
        inertial: Tensor,
        keep_visual: Tensor,
        keep_inertial: Tensor,
        state: tuple[Tensor, Tensor] | None = None,
        gyro_rotation: Tensor | None = None,
    ) -> tuple[Tensor, tuple[Tensor, Tensor]]:
        """Fusion, LSTM and head over :meth:`encode`'s features, each modality times its keep-mask
        (:meth:`modality_masks`; the gyro prior goes with the inertial one).

        Shape:
            - visual: (B, T-1, V); inertial: (B, T-1, I); keep masks: (B, 1, 1).
            - Output: (B, T-1, 6) relative poses and the LSTM state after the window.
        """
        visual, inertial = visual * keep_visual, inertial * keep_inertial
        features, state = self.lstm(self.fusion(visual, inertial), state)
        motion = self.head(features)
        if self.config.gyro_prior:
            learned = motion[..., ROTATION] if self.config.gyro_correction else motion[..., ROTATION] * (1 - keep_inertial)
            motion = torch.cat([motion[..., TRANSLATION], learned + gyro_rotation * keep_inertial], dim=-1)
        return motion, state

    def modality_masks(self, batch: int, modality: str, like: Tensor) -> tuple[Tensor, Tensor]:
        """(B, 1, 1) keep-masks of the visual and inertial features (the gyro prior goes with the inertial).

        ``modality`` switches one off for the whole batch; otherwise, in training, ``config.modality_dropout``
        switches one off, chosen at random, for that share of the windows.
        """
        keep_visual = torch.full((batch, 1, 1), float(modality != "inertial"), dtype=like.dtype, device=like.device)
        keep_inertial = torch.full_like(keep_visual, float(modality != "vision"))
        if self.training and self.config.modality_dropout > 0 and modality == "both":
            dropped = torch.rand(batch, 1, 1, device=like.device) < self.config.modality_dropout
            drop_visual = torch.rand(batch, 1, 1, device=like.device) < 0.5
            keep_visual = keep_visual * ~(dropped & drop_visual)
            keep_inertial = keep_inertial * ~(dropped & ~drop_visual)
        return keep_visual, keep_inertial


def rgb_pair_conv1_to_gray(weight: Tensor, in_channels: int) -> Tensor:
    """Maps FlowNetS's conv1 weight (out, 6, k, k) for two RGB frames to ``in_channels`` grayscale frames.

    A grayscale frame replicated over R, G and B meets the sum of the three colour filters, so each
    frame's three colour slices are summed.
    """
    if weight.shape[1] == in_channels:
        return weight
    if weight.shape[1] != 3 * in_channels:
        raise ValueError(f"cannot adapt a conv1 with {weight.shape[1]} input channels to {in_channels}")
    return weight.view(weight.shape[0], in_channels, 3, *weight.shape[2:]).sum(dim=2)


def widen_pair_conv1(weight: Tensor, frame_channels: int) -> Tensor:
    """Maps a conv1 weight (out, 2, k, k) over two grayscale frames to frames of ``frame_channels`` channels
    stacked (out, 2 * frame_channels, k, k): each frame's first channel keeps its filter, the added channels
    start at zero, so the widened encoder reads exactly what the narrow one read until training moves them.
    """
    if weight.shape[1] != 2:
        raise ValueError(f"cannot widen a conv1 with {weight.shape[1]} input channels (expected 2 grayscale frames)")
    wide = weight.new_zeros(weight.shape[0], 2, frame_channels, *weight.shape[2:])
    wide[:, :, 0] = weight
    return wide.flatten(1, 2)


def load_flownets_checkpoint(encoder: FlowNetSEncoder, path: str | os.PathLike) -> list[str]:
    """Loads a FlowNetS checkpoint (``{"state_dict": ...}`` in a ``.pth.tar``) into the encoder.

    The layers up to conv6 are taken (conv1 adapted to grayscale); the final Linear keeps its
    initialisation, since its input size depends on the image size.

    Returns:
        The encoder parameters that were loaded.
    """
    path = Path(path).expanduser()
    if not path.is_file():
        raise FileNotFoundError(
            f"{path}: FlowNetS checkpoint not found. Download flownets_bn_EPE2.459.pth.tar (FlowNetPytorch) "
            "on a machine with network access and pass its local path as model.flownets_checkpoint"
        )
    checkpoint = read_torch_file(path, "FlowNetS checkpoint")
    source = checkpoint.get("state_dict", checkpoint) if isinstance(checkpoint, dict) else None
    if not isinstance(source, dict):
        raise ValueError(f"{path}: expected a dict with a 'state_dict'")
    target = encoder.state_dict()
    layer_names = {name for name, _, _ in FLOWNETS_LAYERS}
    loaded = {}
    for key, value in source.items():
        if key.split(".")[0] not in layer_names or key not in target:
            continue
        if key == "conv1.0.weight":
            value = rgb_pair_conv1_to_gray(value, 2)
            if target[key].shape[1] != 2:  # frames of several channels: the raw one takes the filters
                value = widen_pair_conv1(value, target[key].shape[1] // 2)
        if value.shape != target[key].shape:
            raise ValueError(f"{path}: {key} has shape {tuple(value.shape)}, the encoder expects {tuple(target[key].shape)}")
        loaded[key] = value
    if not loaded:
        raise ValueError(f"{path}: no FlowNetS encoder weights (conv1.0.weight, ...) in the checkpoint")
    encoder.load_state_dict({**target, **loaded})
    return sorted(loaded)
