"""Gyro derotation: each frame pair's second frame turned back by the gyro's rotation, so that the
visual encoder sees only the image motion that translation makes.

A camera that only turns sees its frame move by the homography ``K R K^-1`` (``R`` the rotation from
the second camera to the first, ``K`` the pinhole camera matrix at the network's size), whatever the
scene. Warping the second frame by it leaves the pair as if taken with the first frame's orientation:
fast turns, which the network would otherwise have to tell apart from translation, are gone before
the encoder. The rotation itself comes from the gyro (``model.gyro_prior``).

The camera is stored resolution-free, as ``(fx / W, fy / H, (cx + 1/2) / W, (cy + 1/2) / H)`` of the
native frames (:func:`normalised_intrinsics`), since the frames are only resized on the way in.
"""

from __future__ import annotations

import logging

import numpy as np
import torch
from torch import Tensor, nn
from torch.nn import functional as F

from duvio.data.aqualoc import HARBOR_CALIBRATION
from duvio.data.records import Calibration

log = logging.getLogger(__name__)


def normalised_intrinsics(intrinsics: np.ndarray, resolution: tuple[int, int]) -> list[float]:
    """Kalibr ``(fx, fy, cx, cy)`` of frames of ``resolution`` (W, H) -> the resolution-free camera."""
    fx, fy, cx, cy = (float(v) for v in intrinsics)
    width, height = (float(v) for v in resolution)
    return [fx / width, fy / height, (cx + 0.5) / width, (cy + 0.5) / height]


HARBOR_CAMERA = normalised_intrinsics(HARBOR_CALIBRATION.intrinsics, HARBOR_CALIBRATION.resolution)
"""The resolution-free camera of the AQUALOC harbor calibration (the one duvio's generator renders with)."""


def camera_matrix(camera: Tensor, image_size: tuple[int, int]) -> Tensor:
    """(4,) resolution-free camera -> (3, 3) pinhole matrix of frames resized to ``image_size`` (W, H)."""
    width, height = image_size
    fx, fy, cx, cy = camera[0] * width, camera[1] * height, camera[2] * width - 0.5, camera[3] * height - 0.5
    zero, one = torch.zeros_like(fx), torch.ones_like(fx)
    return torch.stack([fx, zero, cx, zero, fy, cy, zero, zero, one]).view(3, 3)


def euler_xyz_to_matrix(angles: Tensor) -> Tensor:
    """(..., 3) extrinsic x-y-z Euler angles (the pose vector's rotation part) -> (..., 3, 3)."""
    cos, sin = angles.cos(), angles.sin()
    zero, one = torch.zeros_like(angles[..., 0]), torch.ones_like(angles[..., 0])
    cx, cy, cz = cos.unbind(-1)
    sx, sy, sz = sin.unbind(-1)
    rx = torch.stack([one, zero, zero, zero, cx, -sx, zero, sx, cx], -1)
    ry = torch.stack([cy, zero, sy, zero, one, zero, -sy, zero, cy], -1)
    rz = torch.stack([cz, -sz, zero, sz, cz, zero, zero, zero, one], -1)
    shape = (*angles.shape[:-1], 3, 3)
    return rz.view(shape) @ ry.view(shape) @ rx.view(shape)


def inverse_camera_matrix(camera: Tensor, image_size: tuple[int, int]) -> Tensor:
    """The inverse of :func:`camera_matrix` in closed form (exports have no matrix inverse)."""
    k = camera_matrix(camera, image_size)
    fx, fy, cx, cy = k[0, 0], k[1, 1], k[0, 2], k[1, 2]
    zero, one = torch.zeros_like(fx), torch.ones_like(fx)
    return torch.stack([1 / fx, zero, -cx / fx, zero, 1 / fy, -cy / fy, zero, zero, one]).view(3, 3)


def derotate(frames: Tensor, rotation: Tensor, camera: Tensor) -> Tensor:
    """Warps each frame by ``K R K^-1``: the view it would give with the orientation ``R`` turned back.

    Each output pixel ``p`` samples the frame at ``K R^T K^-1 p`` (bilinear; pixels from outside the
    frame repeat its border). The camera is taken as a pinhole: a fisheye's distortion is ignored.
    The warp is computed in float32 (at least) with autocast off, and returned in the frames' dtype:
    under bf16 autocast its matrix products round the pixel coordinates to half a pixel at 128 wide,
    which shifts the frame by a fraction of a pixel, and a network trained in ``bf16-mixed`` then
    learns that shift as a constant translation that is not there when it runs in float32.

    Shape:
        frames: (N, C, H, W); rotation: (N, 3) Euler angles of the camera rotation from this frame to
        the one it is compared with; camera: (4,) resolution-free -> (N, C, H, W).
    """
    dtype = torch.promote_types(frames.dtype, torch.float32)
    with torch.autocast(frames.device.type, enabled=False):
        return _warp(frames.to(dtype), rotation, camera).to(frames.dtype)


def _warp(frames: Tensor, rotation: Tensor, camera: Tensor) -> Tensor:
    """:func:`derotate` in the frames' dtype."""
    height, width = frames.shape[-2:]
    camera = camera.to(frames.dtype)
    k, k_inv = camera_matrix(camera, (width, height)), inverse_camera_matrix(camera, (width, height))
    back = k @ euler_xyz_to_matrix(rotation.to(frames.dtype)).transpose(-1, -2) @ k_inv  # (N, 3, 3)
    v, u = torch.meshgrid(
        torch.arange(height, dtype=frames.dtype, device=frames.device),
        torch.arange(width, dtype=frames.dtype, device=frames.device),
        indexing="ij",
    )
    pixels = torch.stack([u, v, torch.ones_like(u)], -1).view(1, -1, 3, 1)  # (1, H*W, 3, 1)
    source = (back[:, None] @ pixels).squeeze(-1)  # (N, H*W, 3)
    xy = source[..., :2] / source[..., 2:]
    scale = torch.tensor([2 / (width - 1), 2 / (height - 1)], dtype=frames.dtype, device=frames.device)
    grid = (xy * scale - 1).view(-1, height, width, 2)
    return F.grid_sample(frames, grid, mode="bilinear", padding_mode="border", align_corners=True)


def same_camera(a: list[float], b: list[float], tolerance: float = 1e-3) -> bool:
    """Whether two resolution-free cameras agree within ``tolerance`` (relative)."""
    return bool(np.allclose(a, b, rtol=tolerance, atol=0.0))


def training_camera(names: list[str], calibrations: list[Calibration], tolerance: float = 1e-3) -> list[float]:
    """The one resolution-free camera of a training split's sequences.

    Raises:
        ValueError: two sequences' cameras differ by more than ``tolerance`` (relative), naming them.
    """
    cameras = [normalised_intrinsics(c.intrinsics, c.resolution) for c in calibrations]
    for name, camera in zip(names[1:], cameras[1:]):
        if not same_camera(camera, cameras[0], tolerance):
            raise ValueError(
                f"model.derotate needs one camera for the training split: {names[0]} has {cameras[0]}, {name} has "
                f"{camera} (fx/W, fy/H, cx/W, cy/H); train cameras apart, or set model.derotate=false"
            )
    return cameras[0]


def warn_if_other_camera(net: nn.Module, name: str, calibration: Calibration) -> None:
    """Logs a warning when ``net`` derotates (it holds a ``camera``) with another camera than ``name``'s."""
    trained = getattr(net, "camera", None)
    if trained is None:
        return
    camera = normalised_intrinsics(calibration.intrinsics, calibration.resolution)
    if not same_camera(camera, trained.tolist()):
        log.warning(
            f"{name}: its camera {[round(v, 4) for v in camera]} (fx/W, fy/H, cx/W, cy/H) is not the one the network "
            f"derotates with ({[round(v, 4) for v in trained.tolist()]}): its frames are turned back with the training camera"
        )
