"""What every dataset source gives for a sequence, whatever its format on disk.

A source (:mod:`duvio.data.aqualoc`, :mod:`duvio.data.euroc`) reads one sequence into a
:class:`Recording`: stamped frames, the IMU, the ground truth as stamped camera poses and the
calibration. :func:`duvio.data.sync.synchronize` works from that alone.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from hydra.utils import instantiate

from duvio.config import absolute


@dataclass(frozen=True)
class ImageIndex:
    """The image CSV: (N,) camera timestamps in ns, frame file names, and their folder."""

    csv_path: Path
    image_dir: Path
    timestamps_ns: np.ndarray
    filenames: tuple[str, ...]
    frame_numbers: np.ndarray

    def paths(self) -> list[Path]:
        return [self.image_dir / name for name in self.filenames]


@dataclass(frozen=True)
class ImuData:
    """The IMU CSV: (N,) timestamps in ns (IMU clock), (N, 3) gyro (rad/s) and accel (m/s^2)."""

    path: Path
    timestamps_ns: np.ndarray
    gyro: np.ndarray
    accel: np.ndarray


@dataclass(frozen=True)
class PoseTrack:
    """Ground truth: (M,) strictly increasing camera-clock stamps (ns) and (M, 4, 4) camera-to-world poses."""

    path: Path
    timestamps_ns: np.ndarray
    poses: np.ndarray


@dataclass(frozen=True)
class Calibration:
    """Kalibr camera and camera-IMU calibration."""

    resolution: tuple[int, int]
    intrinsics: np.ndarray
    distortion_model: str
    distortion_coeffs: np.ndarray
    T_cam_imu: np.ndarray
    timeshift_cam_imu: float

    @property
    def camera_matrix(self) -> np.ndarray:
        fx, fy, cx, cy = self.intrinsics
        return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class ImuNoise:
    """Kalibr IMU noise densities (continuous time) and the update rate."""

    accelerometer_noise_density: float
    accelerometer_random_walk: float
    gyroscope_noise_density: float
    gyroscope_random_walk: float
    update_rate: float


@dataclass(frozen=True)
class Recording:
    """One sequence as a source read it (the arguments of :func:`duvio.data.sync.synchronize`)."""

    name: str
    images: ImageIndex
    imu: ImuData
    groundtruth: PoseTrack
    calibration: Calibration


class Source(Protocol):
    """A dataset on disk: its sequences by number, each read and validated into a :class:`Recording`."""

    root: Path

    def available(self) -> list[int]:
        """The sequence numbers present."""
        ...

    def sequence_name(self, number: int) -> str:
        """A short name such as ``h01`` or ``MH_01_easy``."""
        ...

    def read(self, number: int, check_files: bool = True) -> Recording:
        """Reads and validates one sequence (``check_files``: that every frame file exists)."""
        ...


def open_source(data: Any) -> Source:
    """The source a data config names (``data.source``, built by ``hydra.utils.instantiate``) at ``data.root``."""
    return instantiate(data.source, root=absolute(data.root))
