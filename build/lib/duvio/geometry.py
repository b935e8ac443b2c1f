"""Rigid-body geometry shared by the whole project (NumPy, float64).

Conventions, defined here once and used everywhere:

* A pose ``T`` is a 4x4 homogeneous camera-to-world matrix (``p_world = T @ p_cam``).
* The relative pose between frames ``i`` and ``j`` is ``T_i^-1 T_j``: the motion of frame ``j``
  expressed in camera frame ``i`` (:func:`relative_pose`).
* A 6-vector pose is ordered :data:`POSE_VECTOR_NAMES` = ``(tx, ty, tz, rx, ry, rz)``: translation in
  metres, then Euler angles in radians with ``R = Rz(rz) @ Ry(ry) @ Rx(rx)`` (scipy's extrinsic
  ``"xyz"``).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

POSE_VECTOR_NAMES = ("tx", "ty", "tz", "rx", "ry", "rz")
TRANSLATION = slice(0, 3)
ROTATION = slice(3, 6)
EULER_SEQUENCE = "xyz"
GRAVITY_WORLD = np.array([0.0, 0.0, -9.81])
"""Gravity in the world frame (z up), m/s^2."""


def make_pose(rotation: np.ndarray, translation: np.ndarray) -> np.ndarray:
    """Builds homogeneous poses.

    Args:
        rotation: (..., 3, 3) rotation matrices.
        translation: (..., 3) translations.

    Returns:
        (..., 4, 4) poses.
    """
    rotation = np.asarray(rotation, dtype=np.float64)
    translation = np.asarray(translation, dtype=np.float64)
    shape = np.broadcast_shapes(rotation.shape[:-2], translation.shape[:-1])
    pose = np.zeros((*shape, 4, 4))
    pose[..., :3, :3] = rotation
    pose[..., :3, 3] = translation
    pose[..., 3, 3] = 1.0
    return pose


def invert_pose(pose: np.ndarray) -> np.ndarray:
    """Inverts (..., 4, 4) rigid poses in closed form."""
    rotation_t = np.swapaxes(pose[..., :3, :3], -1, -2)
    return make_pose(rotation_t, -np.einsum("...ij,...j->...i", rotation_t, pose[..., :3, 3]))


def relative_pose(pose_i: np.ndarray, pose_j: np.ndarray) -> np.ndarray:
    """Motion from frame i to frame j, expressed in frame i: ``T_i^-1 T_j`` (broadcasts)."""
    return invert_pose(pose_i) @ pose_j


def consecutive_relative_poses(poses: np.ndarray) -> np.ndarray:
    """(N, 4, 4) poses -> (N-1, 4, 4) relative poses between neighbours."""
    return relative_pose(poses[:-1], poses[1:])


def chain(start: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """Chains (N, 4, 4) relative poses from a (4, 4) start pose -> (N + 1, 4, 4) poses."""
    poses = np.empty((len(steps) + 1, 4, 4))
    poses[0] = start
    for k, step in enumerate(steps):
        poses[k + 1] = poses[k] @ step
    return poses


def rotation_angle(rotation: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotations -> (...) rotation angles in radians."""
    cos = (np.trace(rotation, axis1=-2, axis2=-1) - 1.0) / 2.0
    return np.arccos(np.clip(cos, -1.0, 1.0))


def pose_to_vector(pose: np.ndarray) -> np.ndarray:
    """(..., 4, 4) poses -> (..., 6) vectors ordered :data:`POSE_VECTOR_NAMES`."""
    flat = pose.reshape(-1, 4, 4)
    euler = Rotation.from_matrix(flat[:, :3, :3]).as_euler(EULER_SEQUENCE)
    vector = np.concatenate([flat[:, :3, 3], euler], axis=1)
    return vector.reshape(*pose.shape[:-2], 6)


def vector_to_pose(vector: np.ndarray) -> np.ndarray:
    """(..., 6) vectors ordered :data:`POSE_VECTOR_NAMES` -> (..., 4, 4) poses."""
    vector = np.asarray(vector, dtype=np.float64)
    flat = vector.reshape(-1, 6)
    rotation = Rotation.from_euler(EULER_SEQUENCE, flat[:, ROTATION]).as_matrix()
    return make_pose(rotation, flat[:, TRANSLATION]).reshape(*vector.shape[:-1], 4, 4)


def halfway_motion(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The mean of two (..., 6) pose vectors: the translations' mean and the rotation halfway between
    (on the geodesic from ``a``'s rotation to ``b``'s)."""
    flat_a, flat_b = a.reshape(-1, 6), b.reshape(-1, 6)
    ra, rb = (Rotation.from_euler(EULER_SEQUENCE, v[:, ROTATION]) for v in (flat_a, flat_b))
    halfway = ra * Rotation.from_rotvec((ra.inv() * rb).as_rotvec() / 2.0)
    translation = (flat_a[:, TRANSLATION] + flat_b[:, TRANSLATION]) / 2.0
    return np.concatenate([translation, halfway.as_euler(EULER_SEQUENCE)], axis=1).reshape(a.shape)


def poses_from_quaternions(positions: np.ndarray, quat_xyzw: np.ndarray) -> np.ndarray:
    """(N, 3) positions and (N, 4) Hamilton quaternions (scalar last) -> (N, 4, 4) poses."""
    return make_pose(Rotation.from_quat(quat_xyzw).as_matrix(), positions)


def quaternions_from_poses(poses: np.ndarray) -> np.ndarray:
    """(N, 4, 4) poses -> (N, 4) unit quaternions ``qx qy qz qw`` with ``qw >= 0``."""
    quat = Rotation.from_matrix(poses[:, :3, :3]).as_quat()
    return np.where(quat[:, 3:4] < 0, -quat, quat)


def interpolate_poses(times: np.ndarray, poses: np.ndarray, query: np.ndarray) -> np.ndarray:
    """Interpolates poses: linear in position, SLERP in rotation.

    Args:
        times: (M,) strictly increasing sample times.
        poses: (M, 4, 4) poses at ``times``.
        query: (N,) times inside ``[times[0], times[-1]]``.

    Returns:
        (N, 4, 4) interpolated poses.
    """
    positions = np.stack([np.interp(query, times, poses[:, k, 3]) for k in range(3)], axis=1)
    rotations = Slerp(times, Rotation.from_matrix(poses[:, :3, :3]))(query).as_matrix()
    return make_pose(rotations, positions)


def skew(vector: np.ndarray) -> np.ndarray:
    """(..., 3) vectors -> (..., 3, 3) skew-symmetric matrices ``[v]_x``."""
    x, y, z = vector[..., 0], vector[..., 1], vector[..., 2]
    zero = np.zeros_like(x)
    return np.stack(
        [np.stack([zero, -z, y], -1), np.stack([z, zero, -x], -1), np.stack([-y, x, zero], -1)], -2
    )


def vee(matrix: np.ndarray) -> np.ndarray:
    """(..., 3, 3) skew-symmetric matrices -> (..., 3) vectors (inverse of :func:`skew`)."""
    return np.stack([matrix[..., 2, 1], matrix[..., 0, 2], matrix[..., 1, 0]], axis=-1)


def path_length(poses: np.ndarray) -> float:
    """Length in metres of the polyline through the (N, 4, 4) poses' positions."""
    return float(np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1).sum())
