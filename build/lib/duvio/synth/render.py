"""Rendering the seabed through the harbor camera: equidistant fisheye, vehicle light, sensor noise."""

from __future__ import annotations

import cv2
import numpy as np

from duvio.data.aqualoc import Calibration
from duvio.synth.seabed import Seabed

WATER_ATTENUATION_PER_M = 0.08
"""Clear-water attenuation of the clean frames (turbidity is added later by the scenarios)."""
AMBIENT = 0.02
BEAM_EXPONENT = 1.0
VIGNETTING_EXPONENT = 0.5
READ_NOISE_GL = 1.5
SHOT_NOISE_GAIN_GL = 0.04


class FisheyeCamera:
    """The Kannala-Brandt (``cv2.fisheye``) camera of a Kalibr calibration, with per-pixel rays."""

    def __init__(self, calibration: Calibration) -> None:
        self.width, self.height = calibration.resolution
        self.K = calibration.camera_matrix
        self.D = np.asarray(calibration.distortion_coeffs, dtype=np.float64)
        v, u = np.mgrid[0 : self.height, 0 : self.width].astype(np.float64)
        normalized = cv2.fisheye.undistortPoints(np.stack([u, v], -1).reshape(1, -1, 2), self.K, self.D)
        rays = np.concatenate([normalized.reshape(-1, 2), np.ones((u.size, 1))], axis=1)
        rays /= np.linalg.norm(rays, axis=1, keepdims=True)
        self.rays = rays.astype(np.float32)
        """(H*W, 3) unit rays in the camera frame, row-major over pixels."""
        border = np.zeros((self.height, self.width), bool)
        border[[0, -1], :] = border[:, [0, -1]] = True
        self.border_rays = rays[border.ravel()]
        cos_axis = self.rays[:, 2].reshape(self.height, self.width)
        self.falloff = (cos_axis ** (BEAM_EXPONENT + VIGNETTING_EXPONENT)).astype(np.float32)
        """Light beam pattern times lens vignetting, (H, W)."""

    def project(self, points_cam: np.ndarray) -> np.ndarray:
        """(N, 3) points in the camera frame -> (N, 2) pixel coordinates."""
        pixels, _ = cv2.fisheye.projectPoints(points_cam.reshape(1, -1, 3).astype(np.float64), np.zeros(3), np.zeros(3), self.K, self.D)
        return pixels.reshape(-1, 2)


def seabed_hits(camera: FisheyeCamera, pose: np.ndarray, rays: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Ray casting onto z = 0: world hit points (N, 3) and ranges (N,) for the camera's rays.

    Rays that do not point down get an infinite range.
    """
    rays = camera.rays if rays is None else rays
    directions = rays @ pose[:3, :3].T.astype(np.float32)
    down = directions[:, 2] < -1e-6
    ranges = np.where(down, -pose[2, 3] / np.where(down, directions[:, 2], -1.0), np.inf).astype(np.float32)
    hits = pose[:3, 3].astype(np.float32) + directions * np.where(np.isfinite(ranges), ranges, 0)[:, None]
    return hits, ranges


def render_frame(
    camera: FisheyeCamera, seabed: Seabed, pose: np.ndarray, exposure: float, rng: np.random.Generator | None
) -> np.ndarray:
    """Renders one 8-bit frame.

    Args:
        camera: the fisheye camera.
        seabed: the albedo tile.
        pose: (4, 4) camera-to-world pose, camera above z = 0 and looking down.
        exposure: gain applied to the radiance (the generator's auto-exposure).
        rng: sensor noise source; ``None`` renders noise-free.

    Returns:
        (H, W) uint8 image.
    """
    hits, ranges = seabed_hits(camera, pose)
    size = seabed.albedo.shape[0]
    map_x = np.mod(hits[:, 0] / seabed.texel_m, size).reshape(camera.height, camera.width)
    map_y = np.mod(hits[:, 1] / seabed.texel_m, size).reshape(camera.height, camera.width)
    albedo = cv2.remap(seabed.albedo, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)
    ranges = ranges.reshape(camera.height, camera.width)
    incidence = pose[2, 3] / ranges  # cosine between the ray and the seabed normal
    transmission = np.exp(-2.0 * WATER_ATTENUATION_PER_M * ranges)
    radiance = albedo * (camera.falloff * incidence * transmission / ranges**2 + AMBIENT)
    signal = np.clip(radiance * exposure * 255.0, 0, 255)
    if rng is not None:
        sigma = np.sqrt(READ_NOISE_GL**2 + SHOT_NOISE_GAIN_GL * signal)
        signal = signal + sigma * rng.standard_normal(signal.shape, dtype=np.float32)
    return np.clip(np.rint(signal), 0, 255).astype(np.uint8)


def exposure_for_altitude(altitude_m: np.ndarray, target: float = 0.5, albedo: float = 0.42) -> np.ndarray:
    """Gain that brings a flat seabed of ``albedo`` at ``altitude_m`` to ``target`` at the image centre."""
    centre = albedo * (np.exp(-2.0 * WATER_ATTENUATION_PER_M * altitude_m) / altitude_m**2 + AMBIENT)
    return target / centre
