"""Synchronisation: IMU resampled onto the frame grid, ground truth interpolated onto every frame.

Grid convention (named once): between frames ``k`` and ``k+1`` the IMU is resampled at ``n`` equal
intervals, ``n`` the ratio of the IMU's rate to the camera's (:func:`grid_intervals`; 10 for
AQUALOC's and EuRoC's 200 Hz IMU and 20 Hz camera, :data:`IMU_INTERVALS_PER_FRAME`), so grid sample
``n k`` falls on frame ``k``'s timestamp (after the camera-IMU time shift) and the window of frame
pair ``k`` is samples ``n k .. n k + n`` (``n + 1`` readings, neighbours share an end sample).
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from duvio import geometry, inertial
from duvio.data import aqualoc
from duvio.data.aqualoc import Site
from duvio.data.records import (
    Calibration,
    ImageIndex,
    ImuData,
    PoseTrack,
    Recording,
    Source,
)
from duvio.errors import DataFormatError

log = logging.getLogger(__name__)

IMU_INTERVALS_PER_FRAME = 10
"""The grid of a 200 Hz IMU and a 20 Hz camera (AQUALOC, EuRoC): the pose network's default."""
IMU_WINDOW_SAMPLES = IMU_INTERVALS_PER_FRAME + 1
MEASURED_WITHIN_NS = 2_500_000
"""A frame counts as measured where a ground-truth stamp lies this close (half a 200 Hz period)."""
IMU_CHANNELS = ("w_x", "w_y", "w_z", "a_x", "a_y", "a_z")
"""Channel order of every synchronised IMU array: gyro (rad/s), then specific force (m/s^2)."""


@dataclass(frozen=True)
class SyncReport:
    """What synchronisation did to one sequence."""

    frames: int
    imu_rows: int
    imu_rate_hz: float
    duration_s: float
    gt_poses: int
    interpolated_poses: int
    dropped_frames: int


@dataclass(frozen=True)
class SyncedSequence:
    """One sequence on a common time base.

    Attributes:
        name: short name such as ``h01``.
        images: the image CSV (for the frame cache).
        frame_rows: (N,) rows of ``images`` that are kept.
        timestamps_ns: (N,) camera timestamps of the kept frames.
        imu_timestamps_ns: (n (N-1) + 1,) grid times on the IMU clock, ``n`` = ``imu_per_frame``.
        imu: (n (N-1) + 1, 6) resampled IMU, channels :data:`IMU_CHANNELS`.
        poses: (N, 4, 4) camera-to-world poses.
        has_groundtruth: (N,) True where the pose is a ground-truth pose, not an interpolated one.
        calibration: the sequence's calibration.
        report: counts for the whole sequence (before any fraction was taken).
        imu_per_frame: grid intervals per frame pair (:func:`grid_intervals`).
    """

    name: str
    images: ImageIndex
    frame_rows: np.ndarray
    timestamps_ns: np.ndarray
    imu_timestamps_ns: np.ndarray
    imu: np.ndarray
    poses: np.ndarray
    has_groundtruth: np.ndarray
    calibration: Calibration
    report: SyncReport
    imu_per_frame: int = IMU_INTERVALS_PER_FRAME

    @property
    def num_frames(self) -> int:
        return len(self.frame_rows)

    def relative_poses(self) -> np.ndarray:
        """(N-1, 6) motion between consecutive frames, see :mod:`duvio.geometry`."""
        return geometry.pose_to_vector(geometry.consecutive_relative_poses(self.poses))

    def imu_windows(self) -> np.ndarray:
        """(N-1, n + 1, 6) read-only view: the IMU window of every frame pair."""
        windows = sliding_window_view(self.imu, self.imu_per_frame + 1, axis=0)[:: self.imu_per_frame]
        return np.swapaxes(windows, 1, 2)

    def gyro_rotations(self) -> np.ndarray:
        """(N-1, 3) camera rotation of every frame pair from the gyro alone (rotation part of the pose vector)."""
        return camera_gyro_rotations(self.imu_timestamps_ns, self.imu[:, :3], self.calibration.T_cam_imu, self.imu_per_frame)

    def path_length_m(self) -> float:
        return geometry.path_length(self.poses)

    def head(self, fraction: float) -> SyncedSequence:
        """The first ``fraction`` of the frames (at least two), e.g. the paper's one third."""
        if not 0.0 < fraction <= 1.0:
            raise ValueError(f"fraction must be in (0, 1], got {fraction}")
        n = max(2, int(round(self.num_frames * fraction)))
        m = self.imu_per_frame * (n - 1) + 1
        return replace(
            self,
            frame_rows=self.frame_rows[:n],
            timestamps_ns=self.timestamps_ns[:n],
            imu_timestamps_ns=self.imu_timestamps_ns[:m],
            imu=self.imu[:m],
            poses=self.poses[:n],
            has_groundtruth=self.has_groundtruth[:n],
        )


def camera_gyro_rotations(
    grid_ns: np.ndarray, gyro: np.ndarray, T_cam_imu: np.ndarray, per_frame: int = IMU_INTERVALS_PER_FRAME
) -> np.ndarray:
    """(n K + 1,) grid times and gyro samples -> (K, 3) camera rotation of each frame pair (pose-vector order)."""
    times_s = (grid_ns - grid_ns[0]) / 1e9
    in_imu = inertial.preintegrate_rotations(times_s, gyro, per_frame)
    r_ci = T_cam_imu[:3, :3]
    in_camera = geometry.make_pose(r_ci @ in_imu @ r_ci.T, np.zeros((len(in_imu), 3)))
    return geometry.pose_to_vector(in_camera)[:, geometry.ROTATION]


def grid_intervals(frame_times_ns: np.ndarray, imu: ImuData) -> int:
    """IMU grid intervals per frame pair: the IMU's rate over the camera's, rounded (at least 1)."""
    frame_s = float(np.median(np.diff(frame_times_ns))) / 1e9
    imu_rate = (len(imu.timestamps_ns) - 1) / ((imu.timestamps_ns[-1] - imu.timestamps_ns[0]) / 1e9)
    intervals = int(round(frame_s * imu_rate))
    if intervals < 1:
        raise DataFormatError(f"{imu.path}: the IMU ({imu_rate:.1f} Hz) is slower than the camera ({1 / frame_s:.1f} Hz)")
    return intervals


def imu_grid(frame_times_ns: np.ndarray, per_frame: int = IMU_INTERVALS_PER_FRAME) -> np.ndarray:
    """(N,) frame times -> (n (N-1) + 1,) grid times with ``per_frame`` equal intervals per frame pair."""
    start, step = frame_times_ns[:-1], np.diff(frame_times_ns)
    fractions = np.arange(per_frame) / per_frame
    grid = start[:, None] + np.round(step[:, None] * fractions[None, :]).astype(np.int64)
    return np.append(grid.ravel(), frame_times_ns[-1])


def _report_drops(name: str, rows: np.ndarray, keep: np.ndarray, frame_imu_ns: np.ndarray, imu: ImuData) -> None:
    """Logs the frames dropped for lying outside the IMU's span (ground-truth gaps at the ends are usual)."""
    no_imu = int(((frame_imu_ns < imu.timestamps_ns[0]) | (frame_imu_ns > imu.timestamps_ns[-1])).sum())
    if no_imu:
        log.warning(
            f"{name}: {no_imu} of {len(rows)} frames dropped: outside the IMU's time span "
            f"({imu.path}: {(imu.timestamps_ns[-1] - imu.timestamps_ns[0]) / 1e9:.1f} s); {int(keep.sum())} frames kept"
        )


def synchronize(name: str, images: ImageIndex, imu: ImuData, groundtruth: PoseTrack, calibration: Calibration) -> SyncedSequence:
    """Puts frames, IMU and ground truth on one time base; drops frames outside either span."""
    shift_ns = int(round(calibration.timeshift_cam_imu * 1e9))
    frame_imu_ns = images.timestamps_ns + shift_ns  # Kalibr: t_imu = t_cam + shift
    gt_ns = groundtruth.timestamps_ns
    rows = np.arange(len(images.timestamps_ns))
    keep = (images.timestamps_ns >= gt_ns[0]) & (images.timestamps_ns <= gt_ns[-1])
    keep &= (frame_imu_ns >= imu.timestamps_ns[0]) & (frame_imu_ns <= imu.timestamps_ns[-1])
    kept = rows[keep]
    _report_drops(name, rows, keep, frame_imu_ns, imu)
    if len(kept) < 2:
        raise DataFormatError(
            f"{images.csv_path}: fewer than two frames lie inside both the ground truth "
            f"({groundtruth.path.name}) and the IMU ({imu.path.name}) time spans"
        )

    base = int(images.timestamps_ns[kept[0]])
    frame_s = (images.timestamps_ns[kept] - base) / 1e9
    poses = geometry.interpolate_poses((gt_ns - base) / 1e9, groundtruth.poses, frame_s)
    nearest = np.clip(np.searchsorted(gt_ns, images.timestamps_ns[kept]), 1, len(gt_ns) - 1)
    gap = np.minimum(np.abs(gt_ns[nearest] - images.timestamps_ns[kept]), np.abs(gt_ns[nearest - 1] - images.timestamps_ns[kept]))
    has_gt = gap <= MEASURED_WITHIN_NS  # two or more kept frames lie inside the span: two or more stamps

    per_frame = grid_intervals(images.timestamps_ns, imu)
    grid_ns = imu_grid(frame_imu_ns[kept], per_frame)
    imu_s = (imu.timestamps_ns - base) / 1e9
    grid_s = (grid_ns - base) / 1e9
    raw = np.hstack([imu.gyro, imu.accel])
    resampled = np.stack([np.interp(grid_s, imu_s, raw[:, c]) for c in range(6)], axis=1)

    imu_span_s = (imu.timestamps_ns[-1] - imu.timestamps_ns[0]) / 1e9
    report = SyncReport(
        frames=len(rows),
        imu_rows=len(imu.timestamps_ns),
        imu_rate_hz=(len(imu.timestamps_ns) - 1) / imu_span_s,
        duration_s=(images.timestamps_ns[-1] - images.timestamps_ns[0]) / 1e9,
        gt_poses=len(gt_ns),
        interpolated_poses=int((~has_gt).sum()),
        dropped_frames=int(len(rows) - len(kept)),
    )
    return SyncedSequence(
        name=name,
        images=images,
        frame_rows=kept,
        timestamps_ns=images.timestamps_ns[kept],
        imu_timestamps_ns=grid_ns,
        imu=resampled,
        poses=poses,
        has_groundtruth=has_gt,
        calibration=calibration,
        report=report,
        imu_per_frame=per_frame,
    )


def read_synchronized(source: Source, number: int, check_files: bool = True) -> SyncedSequence:
    """Reads one sequence of any source and synchronises it."""
    r: Recording = source.read(number, check_files)
    return synchronize(r.name, r.images, r.imu, r.groundtruth, r.calibration)


def load_sequence(
    root: str | os.PathLike, number: int, site: Site = aqualoc.HARBOR, check_files: bool = True
) -> SyncedSequence:
    """Locates, reads, validates and synchronises one AQUALOC sequence."""
    return read_synchronized(aqualoc.AqualocSource(Path(root), site.name), number, check_files)
