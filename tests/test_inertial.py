"""Strapdown integration and gyro preintegration against motions with closed forms."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from duvio.geometry import GRAVITY_WORLD
from duvio.inertial import InertialState, preintegrate_rotations, strapdown

RATE_HZ = 200


def _times(seconds: float) -> np.ndarray:
    return np.arange(int(seconds * RATE_HZ) + 1) / RATE_HZ


def test_a_level_imu_with_a_rising_push_follows_the_cubic_path():
    # No rotation; world acceleration a(t) = (0.2 + 0.6 t, 0, 0): v = 0.2 t + 0.3 t^2, p = 0.1 t^2 + 0.1 t^3.
    t = _times(1.0)
    accel_world = np.column_stack([0.2 + 0.6 * t, np.zeros_like(t), np.zeros_like(t)])
    start = InertialState(np.eye(3), np.array([0.0, 0.5, 0.0]), np.array([1.0, 2.0, 3.0]))
    states = strapdown(t, np.zeros((len(t), 3)), accel_world - GRAVITY_WORLD, start)
    np.testing.assert_allclose(states.velocity[:, 0], 0.2 * t + 0.3 * t**2, atol=1e-12)  # trapezoid: exact for linear a
    np.testing.assert_allclose(states.velocity[:, 1], 0.5, atol=1e-12)
    expected = np.column_stack([1.0 + 0.1 * t**2 + 0.1 * t**3, 2.0 + 0.5 * t, np.full_like(t, 3.0)])
    np.testing.assert_allclose(states.position, expected, atol=2e-6)  # O(dt^2) for the cubic term
    np.testing.assert_allclose(states.rotation, np.broadcast_to(np.eye(3), states.rotation.shape), atol=1e-15)


def test_a_spinning_imu_turns_at_the_gyro_rate_and_feels_gravity_in_its_own_frame():
    t = _times(2.0)
    rate = np.array([0.0, 0.0, 0.7])  # about world z: gravity stays along the body z axis
    gyro = np.tile(rate, (len(t), 1))
    resting = np.tile(-GRAVITY_WORLD, (len(t), 1))  # the specific force of an IMU at rest, upright
    states = strapdown(t, gyro, resting, InertialState(np.eye(3), np.zeros(3), np.zeros(3)))
    np.testing.assert_allclose(states.rotation, Rotation.from_rotvec(t[:, None] * rate).as_matrix(), atol=1e-12)
    np.testing.assert_allclose(states.position, 0.0, atol=1e-12)
    tilted = Rotation.from_euler("x", 30, degrees=True).as_matrix()
    body_force = np.tile(tilted.T @ -GRAVITY_WORLD, (len(t), 1))
    still = strapdown(t, np.zeros((len(t), 3)), body_force, InertialState(tilted, np.zeros(3), np.zeros(3)))
    np.testing.assert_allclose(still.velocity, 0.0, atol=1e-12)


def test_preintegrated_rotations_chain_to_the_whole_turn():
    t = _times(1.0)
    gyro = np.column_stack([0.3 * np.sin(4 * t), 0.2 * np.ones_like(t), -0.5 * t])
    steps = preintegrate_rotations(t, gyro, 10)
    assert steps.shape == (20, 3, 3)
    whole = strapdown(t, gyro, np.zeros((len(t), 3)), InertialState(np.eye(3), np.zeros(3), np.zeros(3))).rotation
    chained = np.eye(3)
    for k, step in enumerate(steps):
        chained = chained @ step
        np.testing.assert_allclose(chained, whole[10 * (k + 1)], atol=1e-12)
    with pytest.raises(ValueError, match="do not split into steps of 10"):
        preintegrate_rotations(t[:-1], gyro[:-1], 10)
