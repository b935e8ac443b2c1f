"""Strapdown integration of raw IMU samples (gyro in rad/s, specific force in m/s^2)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from duvio.geometry import GRAVITY_WORLD


@dataclass(frozen=True)
class InertialState:
    """IMU states over time: (N, 3, 3) rotations IMU-to-world, (N, 3) velocities and positions."""

    rotation: np.ndarray
    velocity: np.ndarray
    position: np.ndarray


def rotation_increments(times_s: np.ndarray, gyro: np.ndarray) -> np.ndarray:
    """(N,) times and (N, 3) angular rates -> (N-1, 3, 3) rotations between samples (trapezoidal rule)."""
    return Rotation.from_rotvec(0.5 * (gyro[1:] + gyro[:-1]) * np.diff(times_s)[:, None]).as_matrix()


def preintegrate_rotations(times_s: np.ndarray, gyro: np.ndarray, samples_per_step: int) -> np.ndarray:
    """Gyro-only rotation over each block of ``samples_per_step`` intervals, in the IMU frame.

    Args:
        times_s: (K * samples_per_step + 1,) sample times in seconds.
        gyro: (K * samples_per_step + 1, 3) angular rate in the IMU frame.
        samples_per_step: intervals per step (10 per frame pair on the synchronised grid).

    Returns:
        (K, 3, 3) rotation from the IMU frame at the end of each step to the one at its start.
    """
    if (len(times_s) - 1) % samples_per_step:
        raise ValueError(f"{len(times_s)} samples do not split into steps of {samples_per_step} intervals")
    increments = rotation_increments(times_s, gyro).reshape(-1, samples_per_step, 3, 3)
    rotation = increments[:, 0]
    for j in range(1, samples_per_step):
        rotation = rotation @ increments[:, j]
    return rotation


def strapdown(
    times_s: np.ndarray,
    gyro: np.ndarray,
    accel: np.ndarray,
    initial: InertialState,
    gravity: np.ndarray = GRAVITY_WORLD,
) -> InertialState:
    """Integrates IMU samples from an initial state with the trapezoidal rule.

    Args:
        times_s: (N,) sample times in seconds.
        gyro: (N, 3) angular rate in the IMU frame (biases already removed).
        accel: (N, 3) specific force in the IMU frame (biases already removed).
        initial: state at ``times_s[0]`` (arrays of shape (3, 3), (3,), (3,)).
        gravity: gravity vector in the world frame.

    Returns:
        The states at every sample time.
    """
    dt = np.diff(times_s)
    increments = rotation_increments(times_s, gyro)
    rotation = np.empty((len(times_s), 3, 3))
    rotation[0] = initial.rotation
    for k, step in enumerate(increments):
        rotation[k + 1] = rotation[k] @ step
    accel_world = np.einsum("nij,nj->ni", rotation, accel) + gravity
    mean_accel = 0.5 * (accel_world[1:] + accel_world[:-1])
    velocity = np.vstack([initial.velocity, initial.velocity + np.cumsum(mean_accel * dt[:, None], 0)])
    step = velocity[:-1] * dt[:, None] + 0.5 * mean_accel * dt[:, None] ** 2
    position = np.vstack([initial.position, initial.position + np.cumsum(step, axis=0)])
    return InertialState(rotation, velocity, position)
