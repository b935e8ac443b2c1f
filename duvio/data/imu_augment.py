"""Training augmentation of the raw IMU windows: bias and scale errors, extra noise, dropped samples.

What the inertial path meets on a vehicle and not in the recordings it trained on (issue 25): a
bias and a scale error per window (the same on all of its samples, as a real IMU's drift over
half a second), white noise beyond the nominal, and samples the driver dropped (each replaced by
the one before it, as a zero-order hold). Parameter sampling (:meth:`RandomImuErrors.generate_parameters`)
is apart from the op (:func:`imu_errors`). The gyro prior (``gyro_rotation``) keeps the recorded
gyro's rotation: only the network's inertial input is perturbed.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

GYRO, ACCEL = slice(0, 3), slice(3, 6)
IMU_ERRORS_AT_FULL_STRENGTH = {
    "gyro_bias": 0.02,  # rad/s, standard deviation per axis
    "accel_bias": 0.2,  # m/s^2
    "scale": 0.03,  # relative
    "gyro_noise": 0.01,  # rad/s per sample
    "accel_noise": 0.1,  # m/s^2 per sample
    "drop": 0.05,  # probability that a sample is dropped
}
"""The errors' sizes at strength 1 (``data.imu_augmentation``), drawn from zero-mean normals."""


def imu_errors(imu: Tensor, bias: Tensor, scale: Tensor, noise: Tensor, dropped: Tensor) -> Tensor:
    """Applies IMU errors: ``(1 + scale) * imu + bias + noise``, then dropped samples held.

    Shape:
        imu, noise: (B, P, S, 6) (P frame pairs of S samples); bias, scale: (B, 6), one per window;
        dropped: (B, P, S) bool -> (B, P, S, 6).
    """
    corrupted = imu * (1.0 + scale[:, None, None]) + bias[:, None, None] + noise
    flat, held = corrupted.flatten(1, 2), dropped.flatten(1, 2).clone()
    held[:, 0] = False  # the first sample has nothing before it
    index = torch.arange(held.shape[1], device=imu.device).expand_as(held).masked_fill(held, 0)
    last_kept = torch.cummax(index, dim=1).values
    return flat.gather(1, last_kept[..., None].expand_as(flat)).view_as(imu)


class RandomImuErrors(nn.Module):
    """:func:`imu_errors` with random errors of one ``strength`` (0: off; 1: :data:`IMU_ERRORS_AT_FULL_STRENGTH`).

    Shape:
        (B, P, S, 6) raw IMU (channels w, a) -> the same.
    """

    def __init__(self, strength: float) -> None:
        super().__init__()
        if not 0.0 <= strength <= 1.0:
            raise ValueError(f"data.imu_augmentation must be in [0, 1], got {strength}")
        self.strength = strength

    def generate_parameters(self, shape: torch.Size, device: torch.device) -> dict[str, Tensor]:
        """One bias and scale per window, noise and drops per sample (torch's global generator)."""
        b, s = shape[0], {k: self.strength * v for k, v in IMU_ERRORS_AT_FULL_STRENGTH.items()}
        sizes = torch.tensor([s["gyro_noise"]] * 3 + [s["accel_noise"]] * 3, device=device)
        return {
            "bias": torch.randn(b, 6, device=device) * torch.tensor([s["gyro_bias"]] * 3 + [s["accel_bias"]] * 3, device=device),
            "scale": s["scale"] * torch.randn(b, 6, device=device),
            "noise": torch.randn(shape, device=device) * sizes,
            "dropped": torch.rand(shape[:-1], device=device) < s["drop"],
        }

    def forward(self, imu: Tensor) -> Tensor:
        if self.strength == 0.0:
            return imu
        params = self.generate_parameters(imu.shape, imu.device)
        return imu_errors(imu, params["bias"].to(imu.dtype), params["scale"].to(imu.dtype), params["noise"].to(imu.dtype),
                          params["dropped"])
