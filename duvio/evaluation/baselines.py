"""The trivial answers a learned model must beat, as (N-1, 6) relative poses of one sequence, and their
registry (:data:`POSE_BASELINES`: a name, what it needs from the training split, its function).

* ``zero_motion``: no motion at all;
* ``mean_motion``: every frame pair gets the training split's mean translation per frame and the
  gyro-integrated rotation (what a network that ignored the images could learn);
* ``survey_prior``: the same with the mean over the training split's survey sequences alone (the
  paper's h02, h04, h06): a constant-speed survey, the bar a reviewer would set, since a split with
  randomised motion averages to nearly no motion;
* ``imu_only``: strapdown integration of the raw IMU from the true initial state.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass

import numpy as np

from duvio import geometry
from duvio.config import ALL_SEQUENCES, DataConfig
from duvio.data.sync import SyncedSequence, read_synchronized
from duvio.data.windows import mean_translation
from duvio.geometry import ROTATION, TRANSLATION
from duvio.inertial import InertialState, strapdown


def zero_motion(sequence: SyncedSequence) -> np.ndarray:
    """(N-1, 6) zeros."""
    return np.zeros((len(sequence.poses) - 1, 6))


def mean_motion(sequence: SyncedSequence, translation: np.ndarray) -> np.ndarray:
    """(N-1, 6): ``translation`` (the training split's, :func:`duvio.data.windows.mean_translation`) and the
    gyro's rotation for every pair."""
    motion = np.zeros((len(sequence.poses) - 1, 6))
    motion[:, TRANSLATION] = translation
    motion[:, ROTATION] = sequence.gyro_rotations()
    return motion


def imu_only(sequence: SyncedSequence) -> np.ndarray:
    """(N-1, 6) relative poses from strapdown integration of the raw IMU, started from the truth.

    The initial attitude and position are the first ground-truth pose; the initial velocity is the one
    that takes the integrated path through the next measured pose (the position is linear in it), so
    that on an exact IMU the estimate follows the truth, not the interpolation between measurements.
    """
    t_ci = sequence.calibration.T_cam_imu
    imu_poses = sequence.poses @ t_ci  # T_wi = T_wc T_ci
    times = (sequence.imu_timestamps_ns - sequence.imu_timestamps_ns[0]) / 1e9
    gyro, accel = sequence.imu[:, :3], sequence.imu[:, 3:]
    start = InertialState(imu_poses[0, :3, :3], np.zeros(3), imu_poses[0, :3, 3])
    measured = np.flatnonzero(sequence.has_groundtruth)
    target = int(measured[1]) if len(measured) > 1 and measured[0] == 0 else 1
    at_target = sequence.imu_per_frame * target
    resting = strapdown(times[: at_target + 1], gyro[: at_target + 1], accel[: at_target + 1], start)
    velocity = (imu_poses[target, :3, 3] - resting.position[-1]) / times[at_target]
    states = strapdown(times, gyro, accel, InertialState(start.rotation, velocity, start.position))
    at_frames = slice(None, None, sequence.imu_per_frame)
    camera = geometry.make_pose(states.rotation[at_frames], states.position[at_frames]) @ geometry.invert_pose(t_ci)
    return geometry.pose_to_vector(geometry.consecutive_relative_poses(camera))


@dataclass(frozen=True)
class PoseBaseline:
    """One trivial answer.

    Attributes:
        name: its name in metrics.json, trajectories and tables.
        needs: the training-split statistics it takes (keys of what :func:`training_statistics` gives).
        motion: ``(sequence, statistics) -> (N-1, 6)`` relative poses.
    """

    name: str
    needs: tuple[str, ...]
    motion: Callable[[SyncedSequence, Mapping[str, np.ndarray]], np.ndarray]


POSE_BASELINES = {
    b.name: b
    for b in (
        PoseBaseline("zero_motion", (), lambda sequence, stats: zero_motion(sequence)),
        PoseBaseline("mean_motion", ("mean_translation",), lambda sequence, stats: mean_motion(sequence, stats["mean_translation"])),
        PoseBaseline("imu_only", (), lambda sequence, stats: imu_only(sequence)),
        PoseBaseline("survey_prior", ("survey_translation",), lambda sequence, stats: mean_motion(sequence, stats["survey_translation"])),
    )
}
"""Every pose baseline, in the order of metrics.json and the tables; add one here."""


SURVEY_SEQUENCES = tuple(ALL_SEQUENCES)
"""The harbour's survey sequences (h01-h07); the synthetic sequences from h08 on are randomised motion."""


def survey_translation(data: DataConfig, source) -> np.ndarray | None:
    """(3,) mean translation per frame pair of ``data.train_sequences``' surveys that ``source`` holds
    (all its training sequences where it holds no survey); ``None`` where it holds none of them."""
    available = set(source.available())
    training = [n for n in data.train_sequences if n in available]
    surveys = [n for n in training if n in SURVEY_SEQUENCES] or training
    if not surveys:
        return None
    return mean_translation([read_synchronized(source, n, check_files=False).relative_poses() for n in surveys])


def training_statistics(task, data: DataConfig | None = None, source=None) -> dict[str, np.ndarray]:
    """What a PoseTask checkpoint recorded of its training split, as the baselines need it, and, given
    the dataset (``data`` and its ``source``), the survey prior's translation (:func:`survey_translation`)."""
    statistics = {"mean_translation": task.train_mean_translation.double().cpu().numpy()}
    survey = survey_translation(data, source) if data is not None else None
    if survey is not None:
        statistics["survey_translation"] = survey
    return statistics


def baseline_motions(sequence: SyncedSequence, statistics: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The motion for one sequence of every registered baseline whose statistics are at hand."""
    return {name: baseline.motion(sequence, statistics) for name, baseline in POSE_BASELINES.items()
            if all(key in statistics for key in baseline.needs)}
