"""IMU simulation from a continuous trajectory: exact kinematics, then white noise and bias random walk."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from duvio.data.aqualoc import HARBOR_IMU_NOISE, ImuNoise
from duvio.geometry import GRAVITY_WORLD
from duvio.synth.trajectory import SplineTrajectory

INITIAL_GYRO_BIAS_STD = 0.002  # rad/s
INITIAL_ACCEL_BIAS_STD = 0.03  # m/s^2


@dataclass(frozen=True)
class ImuSamples:
    """Simulated readings at (N,) times: measured (N, 3) gyro and accel, and the biases in them."""

    gyro: np.ndarray
    accel: np.ndarray
    gyro_bias: np.ndarray
    accel_bias: np.ndarray


def ideal_imu(trajectory: SplineTrajectory, T_cam_imu: np.ndarray, times_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Noise-free angular rate and specific force in the IMU frame.

    The IMU is rigidly attached: ``p_cam = T_cam_imu @ p_imu``, so the IMU sits at
    ``p_wc + R_wc t_ci`` with orientation ``R_wc R_ci``.
    """
    kin = trajectory.kinematics(times_s)
    r_ci, t_ci = T_cam_imu[:3, :3], T_cam_imu[:3, 3]
    r_wi = kin.rotation @ r_ci
    accel_world = kin.acceleration + kin.rotation_ddot @ t_ci
    specific_force = np.einsum("nji,nj->ni", r_wi, accel_world - GRAVITY_WORLD)
    gyro = kin.angular_velocity_camera @ r_ci
    return gyro, specific_force


def _random_walk(rng: np.random.Generator, n: int, initial_std: float, density: float, rate: float) -> np.ndarray:
    steps = rng.standard_normal((n, 3)) * density / np.sqrt(rate)
    steps[0] = rng.standard_normal(3) * initial_std
    return np.cumsum(steps, axis=0)


def simulate_imu(
    trajectory: SplineTrajectory,
    T_cam_imu: np.ndarray,
    times_s: np.ndarray,
    rng: np.random.Generator,
    noise: ImuNoise | None = HARBOR_IMU_NOISE,
) -> ImuSamples:
    """Readings at ``times_s``; ``noise=None`` gives exact, bias-free readings."""
    gyro, accel = ideal_imu(trajectory, T_cam_imu, times_s)
    if noise is None:
        zeros = np.zeros_like(gyro)
        return ImuSamples(gyro, accel, zeros, zeros.copy())
    n, rate = len(times_s), noise.update_rate
    gyro_bias = _random_walk(rng, n, INITIAL_GYRO_BIAS_STD, noise.gyroscope_random_walk, rate)
    accel_bias = _random_walk(rng, n, INITIAL_ACCEL_BIAS_STD, noise.accelerometer_random_walk, rate)
    gyro_white = rng.standard_normal((n, 3)) * noise.gyroscope_noise_density * np.sqrt(rate)
    accel_white = rng.standard_normal((n, 3)) * noise.accelerometer_noise_density * np.sqrt(rate)
    return ImuSamples(gyro + gyro_bias + gyro_white, accel + accel_bias + accel_white, gyro_bias, accel_bias)
