"""Odometry as the data arrive: frames and IMU samples with nanosecond stamps in, poses out.

A plain object (no Hydra, no datamodule) for a vehicle or a replay: it keeps the LSTM state from
frame to frame, resamples the IMU between frames as :mod:`duvio.data.sync` does, runs the dehazer
of the checkpoint if it has one (one that reads the previous frame gets the stream's last frame;
``duvio-eval``, whose windows each meet their own water, gives a window's first frame its own), and
chains the motions into the current pose. With
``symmetric_window`` it also plays each window backwards on its own (causal time symmetry, as
``duvio-eval time_symmetric=window``) and gives the window's poses once its last frame is in.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from duvio import geometry
from duvio.data.aqualoc import Calibration
from duvio.data.cache import resize_frame
from duvio.data.sync import camera_gyro_rotations, imu_grid
from duvio.data.transforms import to_network_input
from duvio.data.windows import inverse_motion, reversed_batch
from duvio.models.derotation import warn_if_other_camera
from duvio.tasks.pose import PoseTask


@dataclass(frozen=True)
class Step:
    """One frame's result: its stamp (camera clock, ns), the (4, 4) camera-to-world pose, the (6,)
    motion from the previous frame (:data:`duvio.geometry.POSE_VECTOR_NAMES`), and the time the
    network took (ms)."""

    stamp_ns: int
    pose: np.ndarray
    motion: np.ndarray
    latency_ms: float


class StreamingVIO:
    """Feed :meth:`add_imu` (IMU clock) and :meth:`add_frame` (camera clock) in any interleaving.

    A frame is processed as soon as the IMU has reached it (Kalibr: ``t_imu = t_cam + timeshift``);
    both methods return the steps that became ready. With ``symmetric_window`` they come a window at
    a time; :meth:`flush` gives those of a last, shorter window at the end of a recording.

    Args:
        task: the pose network (with its frozen dehazer, if any), in eval mode.
        calibration: the camera-IMU calibration (time shift; extrinsics for the gyro prior).
        initial_pose: camera-to-world pose of the first frame (default: identity).
        device: where the network runs.
        bf16: run the networks under bfloat16 autocast (faster where the device computes in bf16:
            :func:`duvio.hardware.cpu_bf16`, CUDA).
        symmetric_window: frames per window (``data.seq_len``; neighbours share one frame) to play
            backwards as well, each from a zero LSTM state: a pair's motion is the mean of its forward
            estimate and the inverse of its backward one (a constant bias cancels); ``None``: forward only.
    """

    def __init__(
        self, task: PoseTask, calibration: Calibration, initial_pose: np.ndarray | None = None, device: str = "cpu", bf16: bool = False,
        symmetric_window: int | None = None,
    ) -> None:
        if symmetric_window is not None and symmetric_window < 2:
            raise ValueError(f"symmetric_window must be 2 frames or more, got {symmetric_window}")
        self.task = task.to(device).eval()
        self.device = torch.device(device)
        self.bf16 = bf16
        self.calibration = calibration
        warn_if_other_camera(task.net, "the stream", calibration)
        self.shift_ns = int(round(calibration.timeshift_cam_imu * 1e9))
        self.size = tuple(task.frames["image_size"])
        self.cache_size = tuple(task.frames["cache_size"]) if task.frames.get("cache_size") else None
        self.pose = np.eye(4) if initial_pose is None else np.asarray(initial_pose, dtype=np.float64)
        self.state = None
        self.previous: tuple[int, torch.Tensor] | None = None
        self.previous_raw: torch.Tensor | None = None  # the last frame before the dehazer (one that reads the previous frame gets it)
        self.pending: list[tuple[int, torch.Tensor]] = []
        self.last_frame_ns: int | None = None
        self.imu_ns: list[int] = []
        self.imu: list[np.ndarray] = []
        self.symmetric_window = symmetric_window
        self.window: list[tuple] = []  # (stamp, frame seen, IMU window, gyro rotation, forward motion, latency) per pair
        self.window_start: torch.Tensor | None = None  # the frame the window's first pair starts from

    @classmethod
    def from_checkpoint(cls, path: str | Path, calibration: Calibration, **kwargs) -> StreamingVIO:
        return cls(PoseTask.from_checkpoint(path)[0], calibration, **kwargs)

    def add_imu(self, stamp_ns: int, gyro: np.ndarray, accel: np.ndarray) -> list[Step]:
        """One IMU sample: (3,) rad/s and (3,) m/s^2 at ``stamp_ns`` (IMU clock, increasing)."""
        if self.imu_ns and stamp_ns <= self.imu_ns[-1]:
            raise ValueError(f"IMU stamp {stamp_ns} does not follow {self.imu_ns[-1]}")
        self.imu_ns.append(int(stamp_ns))
        self.imu.append(np.concatenate([gyro, accel]).astype(np.float64))
        return self._drain()

    def add_frame(self, stamp_ns: int, frame: np.ndarray) -> list[Step]:
        """One (H, W) uint8 frame at ``stamp_ns`` (camera clock, increasing), of any size: resized as
        training resized it (area interpolation to the cache size the checkpoint records, then to the
        network's size)."""
        if self.last_frame_ns is not None and stamp_ns <= self.last_frame_ns:
            raise ValueError(f"frame stamp {stamp_ns} does not follow {self.last_frame_ns}")
        self.last_frame_ns = int(stamp_ns)
        frame = np.array(resize_frame(np.asarray(frame, dtype=np.uint8), self.cache_size))
        tensor = to_network_input(torch.from_numpy(frame)[None, None].to(self.device), self.size)
        self.pending.append((int(stamp_ns), tensor))
        return self._drain()

    def _drain(self) -> list[Step]:
        steps = []
        while self.pending and self.imu_ns and self.pending[0][0] + self.shift_ns <= self.imu_ns[-1]:
            stamp, frame = self.pending.pop(0)
            started = time.perf_counter()
            with torch.no_grad(), torch.autocast(self.device.type, dtype=torch.bfloat16, enabled=self.bf16):
                seen = self.task.dehaze(frame[:, None], self.previous_raw)[:, 0]  # each frame goes through the dehazer once
                if self.previous is None:
                    steps.append(Step(stamp, self.pose.copy(), np.zeros(6), 0.0))
                else:
                    steps += self._step(stamp, seen, started)
            self.previous, self.previous_raw = (stamp, seen), frame
            self._forget_old_imu()
        return steps

    def _forget_old_imu(self) -> None:
        """Keeps the samples from the one before the last frame on (what the next window needs)."""
        first = int(np.searchsorted(self.imu_ns, self.previous[0] + self.shift_ns, side="right")) - 1
        if first > 0:
            del self.imu_ns[:first], self.imu[:first]

    def _step(self, stamp: int, seen: torch.Tensor, started: float) -> list[Step]:
        """The motion from the previous frame to ``seen`` (the frame as the encoder sees it, dehazed):
        its step, or with ``symmetric_window`` the window's steps once ``seen`` ends a window."""
        per_frame = self.task.net.inertial.window - 1  # the grid the network was trained on
        grid = imu_grid(np.array([self.previous[0], stamp], dtype=np.int64) + self.shift_ns, per_frame)
        samples_ns, samples = np.array(self.imu_ns), np.stack(self.imu)
        window = np.stack([np.interp(grid - grid[0], samples_ns - grid[0], samples[:, c]) for c in range(6)], axis=1)
        gyro_rotation = camera_gyro_rotations(grid, window[:, :3], self.calibration.T_cam_imu, per_frame)
        imu = torch.as_tensor(window, dtype=torch.float32, device=self.device)[None, None]
        gyro = torch.as_tensor(gyro_rotation, dtype=torch.float32, device=self.device)[None]
        motion, self.state = self.task.net(torch.stack([self.previous[1], seen], dim=1), imu, self.state, "both", gyro)
        motion = motion[0, 0].float().cpu().numpy().astype(np.float64)
        latency = 1000.0 * (time.perf_counter() - started)
        if self.symmetric_window is None:
            return self._emit([stamp], motion[None], [latency])
        if not self.window:
            self.window_start = self.previous[1]
        self.window.append((stamp, seen, imu, gyro, motion, latency))
        return self.flush() if len(self.window) == self.symmetric_window - 1 else []

    def flush(self) -> list[Step]:
        """The steps of a window not yet complete (with ``symmetric_window``), played backwards as it is."""
        if not self.window:
            return []
        started = time.perf_counter()
        stamps, seen, imu, gyro, forward, latency = zip(*self.window)
        self.window = []
        frames = torch.stack([self.window_start, *seen], dim=1)
        with torch.no_grad(), torch.autocast(self.device.type, dtype=torch.bfloat16, enabled=self.bf16):
            frames, imu, gyro = reversed_batch(frames, torch.cat(imu, dim=1), torch.cat(gyro, dim=1))
            backward, _ = self.task.net(frames, imu, None, "both", gyro)
        backward = inverse_motion(backward[0].float().cpu().numpy().astype(np.float64))[::-1]
        motions = geometry.halfway_motion(np.stack(forward), backward)
        latency = [*latency[:-1], latency[-1] + 1000.0 * (time.perf_counter() - started)]
        return self._emit(list(stamps), motions, latency)

    def _emit(self, stamps: list[int], motions: np.ndarray, latency: list[float]) -> list[Step]:
        """Chains (P, 6) motions into the pose: one step each."""
        steps = []
        for stamp, motion, ms in zip(stamps, motions, latency):
            self.pose = self.pose @ geometry.vector_to_pose(motion)
            steps.append(Step(stamp, self.pose.copy(), motion, ms))
        return steps
