"""Continuous camera trajectories: quintic splines with exact derivatives, presets h01-h07, TUM input.

The camera hangs under a vehicle body looking down: body x forward, y left, z up; camera x forward,
y right, z (optical axis) down (:data:`R_BODY_CAMERA`). The body's attitude is parametrised by
yaw, pitch and roll (``R_wb = Rz(yaw) Ry(pitch) Rx(roll)``), which is singular only for a camera
looking at the horizon, and that is refused anyway.
"""

from __future__ import annotations

from dataclasses import dataclass
import numpy as np
from scipy.interpolate import make_interp_spline
from scipy.spatial.transform import Rotation

from duvio import geometry

R_BODY_CAMERA = np.diag([1.0, -1.0, -1.0])
KNOT_RATE_HZ = 20.0
_AXES = np.eye(3)


@dataclass(frozen=True)
class Kinematics:
    """Camera kinematics at (N,) times: world positions and their derivatives, R_wc and its derivatives."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    rotation: np.ndarray
    rotation_dot: np.ndarray
    rotation_ddot: np.ndarray

    @property
    def angular_velocity_camera(self) -> np.ndarray:
        """(N, 3) angular rate in the camera frame: vee(R^T dR/dt)."""
        return geometry.vee(np.swapaxes(self.rotation, 1, 2) @ self.rotation_dot)


def _axis_rotation(axis: int, angle: np.ndarray, rate: np.ndarray, accel: np.ndarray) -> tuple[np.ndarray, ...]:
    """exp(angle K) about one axis with its first and second time derivatives."""
    generator = geometry.skew(_AXES[axis])
    rotation = Rotation.from_rotvec(angle[:, None] * _AXES[axis]).as_matrix()
    first = rotation @ generator * rate[:, None, None]
    second = rotation @ (generator @ generator * rate[:, None, None] ** 2 + generator * accel[:, None, None])
    return rotation, first, second


class SplineTrajectory:
    """A camera trajectory through pose samples, C^4 in position and attitude.

    Args:
        times_s: (N,) increasing sample times.
        positions: (N, 3) camera positions in the world (z up, seabed at z = 0).
        attitude: (N, 3) body yaw, pitch, roll in radians, unwrapped.
    """

    def __init__(self, times_s: np.ndarray, positions: np.ndarray, attitude: np.ndarray) -> None:
        degree = min(5, len(times_s) - 1)
        self.t_start, self.t_end = float(times_s[0]), float(times_s[-1])
        self._position = make_interp_spline(times_s, positions, k=degree)
        self._attitude = make_interp_spline(times_s, attitude, k=degree)

    @classmethod
    def from_poses(cls, times_s: np.ndarray, poses: np.ndarray) -> SplineTrajectory:
        """Builds the spline through (N, 4, 4) camera-to-world poses."""
        body = poses[:, :3, :3] @ R_BODY_CAMERA.T
        attitude = np.unwrap(Rotation.from_matrix(body).as_euler("ZYX"), axis=0)
        return cls(times_s, poses[:, :3, 3], attitude)

    def kinematics(self, times_s: np.ndarray) -> Kinematics:
        """Exact derivatives of position and camera rotation at ``times_s``."""
        angles = [self._attitude.derivative(k)(times_s) if k else self._attitude(times_s) for k in range(3)]
        yaw, pitch, roll = (_axis_rotation(axis, *(a[:, i] for a in angles)) for i, axis in enumerate((2, 1, 0)))
        (a, a1, a2), (b, b1, b2), (c, c1, c2) = yaw, pitch, roll
        rotation = a @ b @ c
        rotation_dot = a1 @ b @ c + a @ b1 @ c + a @ b @ c1
        rotation_ddot = (
            a2 @ b @ c + a @ b2 @ c + a @ b @ c2 + 2 * (a1 @ b1 @ c + a1 @ b @ c1 + a @ b1 @ c1)
        )
        return Kinematics(
            position=self._position(times_s),
            velocity=self._position.derivative(1)(times_s),
            acceleration=self._position.derivative(2)(times_s),
            rotation=rotation @ R_BODY_CAMERA,
            rotation_dot=rotation_dot @ R_BODY_CAMERA,
            rotation_ddot=rotation_ddot @ R_BODY_CAMERA,
        )

    def poses(self, times_s: np.ndarray) -> np.ndarray:
        """(N, 4, 4) camera-to-world poses at ``times_s``."""
        body = Rotation.from_euler("ZYX", self._attitude(times_s)).as_matrix()
        return geometry.make_pose(body @ R_BODY_CAMERA, self._position(times_s))


@dataclass(frozen=True)
class MotionPreset:
    """How one synthetic sequence moves and how hard it is.

    Attributes:
        frames: default number of frames (20 Hz).
        speed_mps: mean forward speed.
        turn_rate_dps: typical yaw rate.
        altitude_m: altitude range above the seabed.
        tilt_deg: typical roll and pitch.
        jolts_per_min: abrupt motions (a quick shove of ``jolt_m`` and ``jolt_deg``).
        jolt_m: displacement of one jolt.
        jolt_deg: rotation of one jolt.
        exposure_jumps_per_min: sudden auto-exposure changes.
        gt_missing: ground-truth poses missing in one gap (the real h02, h04, h07 miss some).
    """

    frames: int
    speed_mps: float
    turn_rate_dps: float
    altitude_m: tuple[float, float]
    tilt_deg: float
    jolts_per_min: float
    jolt_m: float
    jolt_deg: float
    exposure_jumps_per_min: float
    gt_missing: int


PRESETS: dict[int, MotionPreset] = {
    1: MotionPreset(600, 0.25, 4.0, (1.8, 2.4), 2.0, 0.0, 0.00, 0.0, 0.0, 0),
    2: MotionPreset(700, 0.30, 6.0, (1.6, 2.6), 3.0, 1.0, 0.03, 2.0, 0.0, 8),
    3: MotionPreset(500, 0.35, 8.0, (1.5, 2.7), 4.0, 2.0, 0.04, 3.0, 1.0, 0),
    4: MotionPreset(700, 0.40, 10.0, (1.3, 2.8), 5.0, 3.0, 0.05, 4.0, 2.0, 11),
    5: MotionPreset(500, 0.45, 12.0, (1.2, 2.9), 6.0, 4.0, 0.06, 5.0, 3.0, 0),
    6: MotionPreset(700, 0.55, 15.0, (1.1, 3.0), 7.0, 6.0, 0.07, 6.0, 4.0, 0),
    7: MotionPreset(400, 0.65, 18.0, (1.0, 3.0), 8.0, 8.0, 0.08, 8.0, 6.0, 2),
}
"""Sequences h01-h07 in increasing difficulty: speed, turn rate, abrupt motion, exposure changes."""


def get_preset(number: int) -> MotionPreset:
    if number not in PRESETS:
        raise KeyError(f"no synthetic preset for sequence {number}; known: {sorted(PRESETS)}")
    return PRESETS[number]


def smooth_noise(times_s: np.ndarray, rng: np.random.Generator, cutoff_hz: float, components: int = 5) -> np.ndarray:
    """A smooth random signal of roughly unit standard deviation, band-limited to ``cutoff_hz``."""
    freqs = rng.uniform(0.2, 1.0, components) * cutoff_hz
    phases = rng.uniform(0, 2 * np.pi, components)
    waves = np.sin(2 * np.pi * freqs[None, :] * times_s[:, None] + phases[None, :])
    return waves.sum(axis=1) * np.sqrt(2.0 / components)


def _jolts(times_s: np.ndarray, rng: np.random.Generator, per_min: float, size: float, dims: int) -> np.ndarray:
    """Sum of quick smooth steps (about 0.3 s each) of random direction and ``size``."""
    count = rng.poisson(per_min * (times_s[-1] - times_s[0]) / 60.0)
    total = np.zeros((len(times_s), dims))
    for onset in rng.uniform(times_s[0] + 1.0, max(times_s[0] + 1.0, times_s[-1] - 1.0), count):
        direction = rng.standard_normal(dims)
        step = 1.0 / (1.0 + np.exp(-(times_s - onset) / 0.05))
        total += step[:, None] * size * direction / np.linalg.norm(direction)
    return total


def preset_trajectory(preset: MotionPreset, duration_s: float, rng: np.random.Generator) -> SplineTrajectory:
    """A random survey-like trajectory over ``[0, duration_s]`` following ``preset``."""
    t = np.arange(0.0, duration_s + 1.0 / KNOT_RATE_HZ, 1.0 / KNOT_RATE_HZ)
    dt = 1.0 / KNOT_RATE_HZ
    heading = rng.uniform(-np.pi, np.pi) + np.cumsum(np.radians(preset.turn_rate_dps) * smooth_noise(t, rng, 0.1)) * dt
    speed = preset.speed_mps * np.clip(1.0 + 0.3 * smooth_noise(t, rng, 0.05), 0.2, None)
    xy = np.cumsum(speed[:, None] * np.column_stack([np.cos(heading), np.sin(heading)]), axis=0) * dt
    low, high = preset.altitude_m
    altitude = low + (high - low) * 0.5 * (1.0 + np.tanh(smooth_noise(t, rng, 0.05)))
    positions = np.column_stack([xy, altitude]) + _jolts(t, rng, preset.jolts_per_min, preset.jolt_m, 3)
    positions[:, 2] = np.clip(positions[:, 2], 0.8 * low, None)
    tilt = np.radians(preset.tilt_deg)
    attitude = np.column_stack([heading, tilt * smooth_noise(t, rng, 0.2), tilt * smooth_noise(t, rng, 0.2)])
    attitude += _jolts(t, rng, preset.jolts_per_min, np.radians(preset.jolt_deg), 3)
    return SplineTrajectory(t, positions, attitude)
