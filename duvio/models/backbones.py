"""Generator encoders from torchvision behind one registry, each returning a five-level feature pyramid.

``create_backbone(name, ...)`` builds ``densenet121``, ``resnet50``, ``mobilenet_v2``, ``vgg16`` or
``vit_b_16``; an unknown name fails with the known ones. Every backbone maps (B, C, H, W) images in
[0, 1] (H and W multiples of 32) to five maps at strides 2, 4, 8, 16 and 32, whose channel counts are
in ``backbone.channels``. Grayscale input is handled by adapting the first convolution (the RGB
filters summed), so ImageNet weights still apply.

Weights: ``pretrained=True`` loads torchvision's ImageNet weights (downloaded to torch's hub cache);
``weights_path`` loads a local torchvision state dict instead, for machines without network access.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import torch
import torch.nn.functional as F
import torchvision.models as tvm
from torch import Tensor, nn

from duvio.errors import read_torch_file

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


class Backbone(nn.Module):
    """A torchvision network cut into five stages (strides 2 to 32).

    Args:
        stages: modules applied in turn; the output of each is one pyramid level.
        channels: output channels of each stage.
        in_channels: image channels (1 for grayscale; RGB weights are adapted).
    """

    def __init__(self, stages: list[nn.Module], channels: list[int], in_channels: int) -> None:
        super().__init__()
        self.stages = nn.ModuleList(stages)
        self.channels = channels
        self.in_channels = in_channels
        mean, std = torch.tensor(IMAGENET_MEAN), torch.tensor(IMAGENET_STD)
        if in_channels != 3:  # grayscale: the mean of the colour statistics, for every channel
            mean, std = mean.mean().repeat(in_channels), std.mean().repeat(in_channels)
        self.register_buffer("mean", mean.view(1, -1, 1, 1), persistent=False)
        self.register_buffer("std", std.view(1, -1, 1, 1), persistent=False)

    def forward(self, images: Tensor) -> list[Tensor]:
        """(B, C, H, W) in [0, 1] -> five maps at strides 2, 4, 8, 16, 32."""
        x = (images - self.mean) / self.std
        features = []
        for stage in self.stages:
            x = stage(x)
            features.append(x)
        return features


def _densenet121(model: tvm.DenseNet) -> tuple[list[nn.Module], list[int]]:
    f = model.features
    stages = [
        nn.Sequential(f.conv0, f.norm0, f.relu0),
        nn.Sequential(f.pool0, f.denseblock1),
        nn.Sequential(f.transition1, f.denseblock2),
        nn.Sequential(f.transition2, f.denseblock3),
        nn.Sequential(f.transition3, f.denseblock4, f.norm5, nn.ReLU(inplace=True)),
    ]
    return stages, [64, 256, 512, 1024, 1024]


def _resnet50(model: tvm.ResNet) -> tuple[list[nn.Module], list[int]]:
    stages = [
        nn.Sequential(model.conv1, model.bn1, model.relu),
        nn.Sequential(model.maxpool, model.layer1),
        model.layer2,
        model.layer3,
        model.layer4,
    ]
    return stages, [64, 256, 512, 1024, 2048]


def _mobilenet_v2(model: tvm.MobileNetV2) -> tuple[list[nn.Module], list[int]]:
    f = model.features
    stages = [f[0:2], f[2:4], f[4:7], f[7:14], f[14:19]]
    return stages, [16, 24, 32, 96, 1280]


def _vgg16(model: tvm.VGG) -> tuple[list[nn.Module], list[int]]:
    f = model.features  # a max-pool after each block (indices 4, 9, 16, 23, 30)
    stages = [f[0:5], f[5:10], f[10:17], f[17:24], f[24:31]]
    return stages, [64, 128, 256, 512, 512]


class ViTPyramid(nn.Module):
    """ViT-B/16 patch tokens as a stride-16 map, turned into a five-level pyramid.

    Position embeddings are interpolated to the input's token grid, so any size divisible by 32
    works. Strides 2, 4 and 8 come from transposed convolutions of the token map (plus a light
    convolutional stem at stride 2 for fine detail), stride 32 from max pooling.
    """

    def __init__(self, model: tvm.VisionTransformer) -> None:
        super().__init__()
        self.vit = model
        width = model.hidden_dim
        self.stem = nn.Sequential(nn.Conv2d(model.conv_proj.in_channels, 32, 3, 2, 1), nn.ReLU(inplace=True))
        self.up8 = nn.ConvTranspose2d(width, 256, 2, 2)
        self.up4 = nn.ConvTranspose2d(256, 128, 2, 2)
        self.up2 = nn.ConvTranspose2d(128, 32, 2, 2)

    def tokens(self, images: Tensor) -> Tensor:
        vit = self.vit
        patches = vit.conv_proj(images)
        b, d, h, w = patches.shape
        x = patches.flatten(2).transpose(1, 2)
        position = vit.encoder.pos_embedding
        grid = int(round((position.shape[1] - 1) ** 0.5))
        spatial = position[:, 1:].reshape(1, grid, grid, d).permute(0, 3, 1, 2)
        spatial = F.interpolate(spatial, size=(h, w), mode="bicubic", align_corners=False).flatten(2).transpose(1, 2)
        cls = vit.class_token.expand(b, -1, -1) + position[:, :1]
        x = torch.cat([cls, x + spatial], dim=1)
        x = vit.encoder.ln(vit.encoder.layers(vit.encoder.dropout(x)))
        return x[:, 1:].transpose(1, 2).reshape(b, d, h, w)

    def forward(self, images: Tensor) -> list[Tensor]:
        s16 = self.tokens(images)
        s8 = self.up8(s16)
        s4 = self.up4(s8)
        s2 = torch.cat([self.up2(s4), self.stem(images)], dim=1)
        return [s2, s4, s8, s16, F.max_pool2d(s16, 2)]


BUILDERS: dict[str, tuple[Callable[..., nn.Module], object, Callable | None]] = {
    "densenet121": (tvm.densenet121, tvm.DenseNet121_Weights.IMAGENET1K_V1, _densenet121),
    "resnet50": (tvm.resnet50, tvm.ResNet50_Weights.IMAGENET1K_V2, _resnet50),
    "mobilenet_v2": (tvm.mobilenet_v2, tvm.MobileNet_V2_Weights.IMAGENET1K_V2, _mobilenet_v2),
    "vgg16": (tvm.vgg16, tvm.VGG16_Weights.IMAGENET1K_V1, _vgg16),
    "vit_b_16": (tvm.vit_b_16, tvm.ViT_B_16_Weights.IMAGENET1K_V1, None),
}
BACKBONES = tuple(BUILDERS)


def replace_first_conv(model: nn.Module, in_channels: int) -> None:
    """Replaces the first Conv2d by one taking ``in_channels``, its RGB filters summed (or repeated)."""
    for parent in model.modules():
        for name, child in parent.named_children():
            if isinstance(child, nn.Conv2d):
                if child.in_channels == in_channels:
                    return
                weight = child.weight.detach().sum(dim=1, keepdim=True).repeat(1, in_channels, 1, 1) / in_channels
                conv = nn.Conv2d(
                    in_channels, child.out_channels, child.kernel_size, child.stride, child.padding,
                    bias=child.bias is not None,
                )
                conv.weight.data.copy_(weight)
                if child.bias is not None:
                    conv.bias.data.copy_(child.bias.detach())
                setattr(parent, name, conv)
                return


def _load_weights(model: nn.Module, name: str, weights, pretrained: bool, weights_path: str | os.PathLike | None) -> None:
    if weights_path:
        state = read_torch_file(weights_path, "backbone weights")
        model.load_state_dict(state.get("state_dict", state) if isinstance(state, dict) else state)
    elif pretrained:
        try:
            model.load_state_dict(weights.get_state_dict(progress=False))
        except Exception as err:  # noqa: BLE001 - any download failure gets the same advice
            raise ValueError(
                f"cannot download the ImageNet weights of {name} ({err}). On a machine with network access, "
                f"fetch {weights.url}, copy it here and pass weights_path=/path/to/{Path(weights.url).name} "
                "(or put it in torch's hub cache, ~/.cache/torch/hub/checkpoints/)"
            ) from err


def create_backbone(
    name: str, in_channels: int = 1, pretrained: bool = False, weights_path: str | os.PathLike | None = None
) -> nn.Module:
    """Builds a backbone by name.

    Args:
        name: one of :data:`BACKBONES`.
        in_channels: image channels (1: grayscale, 3: RGB).
        pretrained: load torchvision's ImageNet weights.
        weights_path: a local torchvision state dict to load instead (takes precedence).

    Returns:
        A module mapping (B, in_channels, H, W) in [0, 1] to five feature maps; ``.channels`` lists
        their channel counts.
    """
    if name not in BUILDERS:
        raise ValueError(f"unknown backbone {name!r}; known: {list(BACKBONES)}")
    build, weights, split = BUILDERS[name]
    model = build(weights=None)
    _load_weights(model, name, weights, pretrained, weights_path)
    replace_first_conv(model, in_channels)
    if split is None:
        pyramid = ViTPyramid(model)
        return _VitBackbone(pyramid, in_channels)
    stages, channels = split(model)
    return Backbone(stages, channels, in_channels)


class _VitBackbone(Backbone):
    """The ViT pyramid with the shared normalisation and channel bookkeeping."""

    def __init__(self, pyramid: ViTPyramid, in_channels: int) -> None:
        width = pyramid.vit.hidden_dim
        super().__init__([pyramid], [64, 128, 256, width, width], in_channels)

    def forward(self, images: Tensor) -> list[Tensor]:
        return self.stages[0]((images - self.mean) / self.std)
