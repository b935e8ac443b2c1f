import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from duvio import geometry


def _random_poses(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return geometry.make_pose(Rotation.random(n, random_state=seed).as_matrix(), rng.normal(size=(n, 3)))


def test_euler_convention_is_rz_ry_rx():
    rx, ry, rz = 0.1, -0.2, 0.3
    pose = geometry.vector_to_pose(np.array([1.0, 2.0, 3.0, rx, ry, rz]))
    expected = (
        Rotation.from_euler("z", rz).as_matrix()
        @ Rotation.from_euler("y", ry).as_matrix()
        @ Rotation.from_euler("x", rx).as_matrix()
    )
    np.testing.assert_allclose(pose[:3, :3], expected, atol=1e-12)
    np.testing.assert_allclose(pose[:3, 3], [1.0, 2.0, 3.0])


def test_vector_round_trip():
    poses = _random_poses(20)
    np.testing.assert_allclose(geometry.vector_to_pose(geometry.pose_to_vector(poses)), poses, atol=1e-10)


def test_relative_pose_is_motion_in_first_frame():
    first = geometry.make_pose(Rotation.from_euler("z", 90, degrees=True).as_matrix(), [1.0, 0.0, 0.0])
    second = geometry.make_pose(Rotation.from_euler("z", 90, degrees=True).as_matrix(), [1.0, 2.0, 0.0])
    # Moving +2 m along world y is moving +2 m along the first camera's x axis.
    vector = geometry.pose_to_vector(geometry.relative_pose(first, second))
    np.testing.assert_allclose(vector, [2.0, 0.0, 0.0, 0.0, 0.0, 0.0], atol=1e-12)
    poses = _random_poses(5, seed=1)
    chained = poses[0] @ np.linalg.multi_dot(list(geometry.consecutive_relative_poses(poses)))
    np.testing.assert_allclose(chained, poses[-1], atol=1e-10)


def test_interpolation_linear_position_slerp_rotation():
    start = geometry.make_pose(np.eye(3), [0.0, 0.0, 0.0])
    end = geometry.make_pose(Rotation.from_euler("z", 80, degrees=True).as_matrix(), [2.0, 4.0, 0.0])
    middle = geometry.interpolate_poses(np.array([0.0, 1.0]), np.stack([start, end]), np.array([0.25]))[0]
    np.testing.assert_allclose(middle[:3, 3], [0.5, 1.0, 0.0])
    np.testing.assert_allclose(Rotation.from_matrix(middle[:3, :3]).as_euler("xyz", degrees=True), [0, 0, 20], atol=1e-9)


def test_quaternion_round_trip_and_path_length():
    poses = _random_poses(10, seed=2)
    quat = geometry.quaternions_from_poses(poses)
    assert np.all(quat[:, 3] >= 0)
    np.testing.assert_allclose(geometry.poses_from_quaternions(poses[:, :3, 3], quat), poses, atol=1e-10)
    line = geometry.make_pose(np.eye(3), np.array([[0, 0, 0], [3, 4, 0], [3, 4, 1]], float))
    assert geometry.path_length(line) == pytest.approx(6.0)


def test_skew_and_vee_are_inverse():
    vector = np.array([0.3, -1.0, 2.0])
    np.testing.assert_allclose(geometry.skew(vector) @ np.array([1.0, 2.0, 3.0]), np.cross(vector, [1.0, 2.0, 3.0]))
    np.testing.assert_allclose(geometry.vee(geometry.skew(vector)), vector)


def test_batched_skew_matrices_are_the_cross_products():
    vectors = np.random.default_rng(3).normal(size=(5, 3))
    others = np.random.default_rng(4).normal(size=(5, 3))
    matrices = geometry.skew(vectors)
    assert matrices.shape == (5, 3, 3)
    np.testing.assert_allclose(np.einsum("nij,nj->ni", matrices, others), np.cross(vectors, others), atol=1e-12)
    np.testing.assert_allclose(geometry.vee(matrices), vectors)


def test_rotation_angle_is_defined_at_half_a_turn():
    axis = np.array([1.0, 3.0, 3.0]) / np.sqrt(19.0)
    half_turn = 2.0 * np.outer(axis, axis) - np.eye(3)  # its trace rounds below -1
    assert np.trace(half_turn) < -1.0
    assert geometry.rotation_angle(half_turn) == pytest.approx(np.pi)
    quarter = Rotation.from_rotvec([0.0, 0.0, np.pi / 2]).as_matrix()
    np.testing.assert_allclose(geometry.rotation_angle(np.stack([np.eye(3), quarter])), [0.0, np.pi / 2], atol=1e-12)


def test_single_precision_motions_are_chained_in_double_precision():
    vector = np.array([0.1, -0.2, 0.3, 0.01, 0.02, -0.03], dtype=np.float32)
    assert geometry.vector_to_pose(vector).dtype == np.float64
    pose = geometry.make_pose(np.eye(3, dtype=np.float32), np.ones(3, dtype=np.float32))
    assert pose.dtype == np.float64


def test_make_pose_broadcasts_rotations_against_translations():
    rotations = Rotation.random(5, random_state=0).as_matrix()
    poses = geometry.make_pose(rotations, [1.0, 2.0, 3.0])
    assert poses.shape == (5, 4, 4)
    np.testing.assert_allclose(poses[:, :3, :3], rotations)
    np.testing.assert_allclose(poses[:, :3, 3], np.tile([1.0, 2.0, 3.0], (5, 1)))
    np.testing.assert_allclose(poses[:, 3], np.tile([0.0, 0.0, 0.0, 1.0], (5, 1)))
    assert geometry.make_pose(np.eye(3), np.zeros((4, 3))).shape == (4, 4, 4)


def test_the_halfway_motion_averages_translations_and_halves_the_rotation_between():
    a = np.array([[0.1, 0.0, -0.2, 0.0, 0.0, 0.1], [1.0, 2.0, 3.0, 0.3, -0.2, 0.1]])
    b = np.array([[0.3, 0.2, 0.0, 0.0, 0.0, 0.5], [1.0, 2.0, 3.0, -0.1, 0.4, 0.2]])
    halfway = geometry.halfway_motion(a, b)
    np.testing.assert_allclose(halfway[:, :3], (a[:, :3] + b[:, :3]) / 2)
    np.testing.assert_allclose(halfway[0, 3:], [0.0, 0.0, 0.3], atol=1e-12)  # about one axis: the mean angle
    np.testing.assert_allclose(geometry.halfway_motion(a, a), a, atol=1e-12)
    r_a, r_b, r_h = (Rotation.from_euler("xyz", v[:, 3:]) for v in (a, b, halfway))
    half = (r_a.inv() * r_h).magnitude()  # as far from either end, half the way between them
    np.testing.assert_allclose(half, (r_h.inv() * r_b).magnitude(), atol=1e-12)
    np.testing.assert_allclose(2 * half, (r_a.inv() * r_b).magnitude(), atol=1e-12)


def test_halfway_motion_keeps_the_shape_it_is_given():
    a, b = np.array([0.2, 0.0, 0.0, 0.0, 0.0, 0.1]), np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.3])
    np.testing.assert_allclose(geometry.halfway_motion(a, b), [0.1, 0.0, 0.0, 0.0, 0.0, 0.2], atol=1e-12)
    assert geometry.halfway_motion(np.tile(a, (2, 3, 1)), np.tile(b, (2, 3, 1))).shape == (2, 3, 6)
