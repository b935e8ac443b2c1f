"""Datasets over cached frames: VIO windows for the pose network, single frames for the dehazer.

Frames leave these datasets as uint8 (conversion, resizing and degradation happen on the device,
see :mod:`duvio.data.datamodule`). Frame caches are opened lazily in each worker process, so a
dataset pickles cheaply and every worker shares the page cache.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset, DistributedSampler

from duvio import geometry
from duvio.data.sync import SyncedSequence

GYRO = slice(0, 3)
"""The gyro's channels in an IMU window (then the specific force)."""


class _CachedFrames:
    """Lazily opened, read-only memmaps of frame caches (one per process)."""

    def __init__(self, cache_paths: list[Path]) -> None:
        self.cache_paths = [Path(p) for p in cache_paths]
        self._arrays: list[np.ndarray] | None = None

    def __getitem__(self, sequence: int) -> np.ndarray:
        if self._arrays is None:
            self._arrays = [np.load(p, mmap_mode="r") for p in self.cache_paths]
        return self._arrays[sequence]

    def __getstate__(self) -> dict:
        return {"cache_paths": self.cache_paths, "_arrays": None}


def inverse_motion(motion: np.ndarray) -> np.ndarray:
    """(N, 6) relative poses -> the (N, 6) relative poses of the reverse motions (``T^-1``)."""
    return geometry.pose_to_vector(geometry.invert_pose(geometry.vector_to_pose(motion.astype(np.float64))))


def reverse_in_time(frames: np.ndarray, imu: np.ndarray, target: np.ndarray, gyro_rotation: np.ndarray) -> tuple[np.ndarray, ...]:
    """The same window played backwards, with geometry and IMU kept consistent.

    Frames and pairs run in reverse order; each target becomes its inverse motion; the gyro is
    negated (the attitude runs backwards), the specific force is kept (the acceleration of a path run
    backwards in time is the same at every instant, and so is gravity in the IMU frame); each IMU
    window runs backwards, so neighbours still share their end samples.

    Args:
        frames: (T, ...) frames.
        imu: (T-1, 11, 6) IMU windows, gyro first.
        target: (T-1, 6) relative poses.
        gyro_rotation: (T-1, 3) gyro-integrated rotations (the rotation part of a pose vector).

    Returns:
        frames, imu, target and gyro_rotation of the reversed window.
    """
    reversed_imu = imu[::-1, ::-1].copy()
    reversed_imu[..., GYRO] *= -1.0
    rotations = np.concatenate([np.zeros_like(gyro_rotation), gyro_rotation], axis=1)
    return (
        frames[::-1].copy(),
        reversed_imu,
        inverse_motion(target)[::-1].astype(target.dtype),
        inverse_motion(rotations)[::-1, geometry.ROTATION].astype(gyro_rotation.dtype),
    )


def reversed_batch(frames: torch.Tensor, imu: torch.Tensor, gyro_rotation: torch.Tensor) -> tuple[torch.Tensor, ...]:
    """One window of network inputs played backwards (:func:`reverse_in_time`), as float32 tensors on
    their device.

    Shape:
        frames: (1, T, C, H, W); imu: (1, T-1, S, 6); gyro_rotation: (1, T-1, 3) -> the same.
    """
    window = [t[0].float().cpu().numpy() for t in (frames, imu, gyro_rotation)]
    target = np.zeros((window[1].shape[0], 6), dtype=np.float32)
    backwards = reverse_in_time(window[0], window[1], target, window[2])
    return tuple(torch.from_numpy(backwards[k])[None].to(frames.device) for k in (0, 1, 3))


def window_starts(num_frames: int, seq_len: int, stride: int, include_tail: bool = False) -> list[tuple[int, int]]:
    """(start, length) of the windows of ``seq_len`` frames every ``stride`` frames.

    With ``include_tail`` a last, shorter window (at least two frames) covers the frames the regular
    windows leave out at the end, so that windows with ``stride = seq_len - 1`` cover the sequence.
    """
    if seq_len < 2 or stride < 1:
        raise ValueError(f"seq_len must be >= 2 and stride >= 1, got {seq_len} and {stride}")
    windows = [(start, seq_len) for start in range(0, num_frames - seq_len + 1, stride)]
    covered = windows[-1][0] + seq_len if windows else 0
    if include_tail and num_frames - max(covered - 1, 0) >= 2:
        start = max(covered - 1, 0)
        windows.append((start, num_frames - start))
    return windows


def mean_translation(targets: list[np.ndarray]) -> np.ndarray:
    """(3,) mean relative translation per frame pair over every pair of every sequence's (P, 6) targets
    (what ``mean_motion`` predicts; computed in float64)."""
    if not targets:
        raise ValueError("mean_motion needs at least one training sequence")
    return np.concatenate([t[:, geometry.TRANSLATION] for t in targets]).astype(np.float64).mean(axis=0)


class PoseWindows(Dataset):
    """Windows of consecutive frames with their IMU and relative-pose targets.

    Each item is a dict: ``frames`` (T, 1, H, W) uint8, ``imu`` (T-1, n + 1, 6) float32 (``n`` the
    sequence's ``imu_per_frame``; channels
    :data:`duvio.data.sync.IMU_CHANNELS`), ``target`` (T-1, 6) float32 relative poses
    (:data:`duvio.geometry.POSE_VECTOR_NAMES`), ``gyro_rotation`` (T-1, 3) float32 camera rotations
    integrated from the gyro alone (for ``model.gyro_prior``), ``measured`` (T,) bool (frames with a
    measured ground-truth pose), ``sequence`` and ``start`` (indices) and ``window``
    (the item's index, a stable id for seeding the evaluation scenarios).

    Args:
        sequences: synchronised sequences (fraction already applied).
        cache_paths: one frame cache per sequence, rows as in the image CSV.
        seq_len: frames per window (paper: 11).
        stride: frames between window starts.
        include_tail: add a last, shorter window per sequence (evaluation over whole sequences).

    An item is asked for by its index, or by ``(index, reverse)`` to play it backwards
    (:func:`reverse_in_time`; :class:`TrainingOrder` draws which).
    """

    def __init__(
        self,
        sequences: list[SyncedSequence],
        cache_paths: list[Path],
        seq_len: int,
        stride: int,
        include_tail: bool = False,
    ) -> None:
        self.names = [s.name for s in sequences]
        self.calibrations = [s.calibration for s in sequences]
        self.frame_rows = [s.frame_rows for s in sequences]
        self.imu = [np.ascontiguousarray(s.imu_windows(), dtype=np.float32) for s in sequences]
        self.targets = [s.relative_poses().astype(np.float32) for s in sequences]
        self.gyro_rotations = [s.gyro_rotations().astype(np.float32) for s in sequences]
        self.measured = [s.has_groundtruth for s in sequences]
        self.frames = _CachedFrames(cache_paths)
        self.index = [
            (s, start, length)
            for s, sequence in enumerate(sequences)
            for start, length in window_starts(sequence.num_frames, seq_len, stride, include_tail)
        ]

    def __len__(self) -> int:
        return len(self.index)

    def __getitem__(self, key: int | tuple[int, bool]) -> dict:
        item, reverse = key if isinstance(key, tuple) else (key, False)
        s, start, length = self.index[item]
        rows = self.frame_rows[s][start : start + length]
        pairs = slice(start, start + length - 1)
        window = np.asarray(self.frames[s][rows]), self.imu[s][pairs], self.targets[s][pairs], self.gyro_rotations[s][pairs]
        frames, imu, target, gyro_rotation = reverse_in_time(*window) if reverse else window
        measured = self.measured[s][start : start + length]
        return {
            "frames": torch.from_numpy(np.ascontiguousarray(frames))[:, None],
            "imu": torch.from_numpy(np.ascontiguousarray(imu)),
            "target": torch.from_numpy(np.ascontiguousarray(target)),
            "gyro_rotation": torch.from_numpy(np.ascontiguousarray(gyro_rotation)),
            "measured": torch.from_numpy(np.ascontiguousarray(measured[::-1] if reverse else measured)),
            "sequence": s,
            "start": start,
            "window": item,
        }


class Frames(Dataset):
    """Single frames: ``frame`` (1, H, W) uint8, ``index`` (item), ``sequence`` (index into ``names``), ``row``;
    with ``next_rows``, also ``next_frame`` (1, H, W), the frame that follows it.

    Args:
        names: sequence names, one per cache.
        cache_paths: frame caches.
        rows: for each cache, the rows (frames) this dataset serves.
        next_rows: for each cache, the row that follows each of ``rows`` (``None``: single frames).
    """

    def __init__(
        self, names: list[str], cache_paths: list[Path], rows: list[np.ndarray], next_rows: list[np.ndarray] | None = None
    ) -> None:
        self.names = names
        self.frames = _CachedFrames(cache_paths)
        self.index = [(s, int(r)) for s, seq_rows in enumerate(rows) for r in seq_rows]
        self.next = None if next_rows is None else [int(r) for seq_rows in next_rows for r in seq_rows]
        if self.next is not None and len(self.next) != len(self.index):
            raise ValueError(f"{len(self.index)} frames but {len(self.next)} next frames")

    def __len__(self) -> int:
        return len(self.index)

    def __getitem__(self, item: int) -> dict:
        s, row = self.index[item]
        frame = torch.from_numpy(np.array(self.frames[s][row]))[None]
        if self.next is None:
            return {"frame": frame, "index": item, "sequence": s, "row": row}
        following = torch.from_numpy(np.array(self.frames[s][self.next[item]]))[None]
        return {"frame": frame, "next_frame": following, "index": item, "sequence": s, "row": row}


class TrainingOrder(DistributedSampler):
    """The shuffled training items of each epoch, each pose window with its time-reversal draw.

    Both are functions of ``(seed, epoch)`` alone, where the epoch is this sampler's own count of
    iterations, starting at ``start_epoch`` (what a checkpoint recorded, see
    :meth:`duvio.data.datamodule.PoseDataModule.state_dict`). Lightning's ``set_epoch`` is ignored:
    Lightning iterates the training loader once before it restores a checkpoint, and serves the
    first epoch from that iteration. So a resumed run sees exactly the items an uninterrupted run
    would, whatever the workers; under DDP each rank takes its share.

    Args:
        dataset: the training items.
        seed: the order's seed (the run's, or ``data.order_seed``).
        time_reversal: probability that a window is played backwards; above 0 the sampler yields
            ``(index, reverse)`` keys (:class:`PoseWindows`), else plain indices.
        start_epoch: the epoch of the first iteration.
        num_replicas: DDP world size.
        rank: this process's rank.
    """

    def __init__(
        self, dataset: Dataset, seed: int, time_reversal: float = 0.0, start_epoch: int = 0, num_replicas: int = 1, rank: int = 0
    ) -> None:
        if not 0.0 <= time_reversal <= 1.0:
            raise ValueError(f"data.time_reversal is a probability in [0, 1], got {time_reversal}")
        super().__init__(dataset, num_replicas=num_replicas, rank=rank, shuffle=True, seed=seed)
        self.time_reversal = time_reversal
        self.next_epoch = start_epoch

    def set_epoch(self, epoch: int) -> None:
        """Ignored: the epoch is this sampler's count of iterations (see above)."""

    def __iter__(self) -> Iterator:
        self.epoch, self.next_epoch = self.next_epoch, self.next_epoch + 1
        indices = list(super().__iter__())
        if not self.time_reversal:
            return iter(indices)
        draws = torch.Generator().manual_seed(int(np.random.SeedSequence([self.seed, self.epoch, self.rank]).generate_state(1)[0]))
        reverse = (torch.rand(len(indices), generator=draws) < self.time_reversal).tolist()
        return iter(list(zip(indices, reverse)))
