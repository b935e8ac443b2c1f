"""Continuous camera trajectories: quintic splines with exact derivatives, presets, TUM input.

Sequences h01-h07 are surveys (forward along the heading, harder and faster from h01 to h07);
sequences 8-34 move as a remotely operated vehicle does (:data:`MOTION_CHARACTERS`): in any
direction relative to the heading, with starts, stops, hovering, turns on the spot, altitude
changes, wobble and jolts; sequences 35 and up move smoothly, in one of the
:data:`SMOOTH_FAMILIES` each (velocity and yaw rate as smoothed Ornstein-Uhlenbeck processes, no
piecewise-constant commands).

The camera hangs under a vehicle body looking down: body x forward, y left, z up; camera x forward,
y right, z (optical axis) down (:data:`R_BODY_CAMERA`). The body's attitude is parametrised by
yaw, pitch and roll (``R_wb = Rz(yaw) Ry(pitch) Rx(roll)``), which is singular only for a camera
looking at the horizon, and that is refused anyway.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.interpolate import make_interp_spline
from scipy.ndimage import gaussian_filter1d
from scipy.signal import lfilter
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
        character: ``survey`` (forward along the heading) or one of :data:`MOTION_CHARACTERS`.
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
    character: str = "survey"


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


SMOOTH_FAMILIES = ("cruise", "back_and_forth", "circling", "drift", "hover_turns")
"""Smooth motion as real vehicles and hand-held cameras move (:func:`smooth_family_trajectory`):
cruising with varying speed and yaw, back and forth along one direction, circling, a slow drift that
keeps accelerating and turning, hovering with turns."""
MOTION_CHARACTERS = ("lateral", "backwards", "hovering", "mixed", *SMOOTH_FAMILIES)
"""How the randomised-motion sequences move: mostly sideways, mostly backwards, hovering with turns
on the spot, a mix of every direction, speed and turn (piecewise commands), or a smooth family."""
FIXED_CHARACTERS = {8: "lateral", 9: "backwards", 10: "hovering"}
"""Sequences 8-10 have one character each (held-out tests of different motion); 11-34 are ``mixed``."""
FIRST_SMOOTH = 35
"""Sequences from 35 on take :data:`SMOOTH_FAMILIES` in turn (35 cruise, 36 back and forth, ...; the
released recipes hold out 90-94, one of each)."""
LAST_SEQUENCE = 99
"""Two-digit sequence numbers, as in the AQUALOC file names."""


def motion_character(number: int) -> str:
    """The character of randomised-motion sequence ``number`` (8-99)."""
    if number >= FIRST_SMOOTH:
        return SMOOTH_FAMILIES[(number - FIRST_SMOOTH) % len(SMOOTH_FAMILIES)]
    return FIXED_CHARACTERS.get(number, "mixed")


def random_motion_preset(character: str) -> MotionPreset:
    """The preset of a randomised-motion sequence: up to 0.7 m/s and 25 deg/s, 1.2-2.8 m altitude
    (1.7-2.1 m when hovering); the smooth families have no jolts (their own ranges:
    :func:`smooth_family_trajectory`)."""
    if character not in MOTION_CHARACTERS:
        raise ValueError(f"unknown motion character {character!r}; known: {MOTION_CHARACTERS}")
    altitude = (1.7, 2.1) if character in ("hovering", "hover_turns") else (1.2, 2.8)
    jolts = 0.0 if character in SMOOTH_FAMILIES else 2.0
    return MotionPreset(600, 0.7, 25.0, altitude, 4.0, jolts, 0.04, 3.0, 1.0, 0, character)


def get_preset(number: int) -> MotionPreset:
    """h01-h07: the survey presets; 8-99: randomised motion (:func:`motion_character`)."""
    if number in PRESETS:
        return PRESETS[number]
    if max(PRESETS) < number <= LAST_SEQUENCE:
        return random_motion_preset(motion_character(number))
    raise ValueError(f"no synthetic preset for sequence {number}; known: 1-{LAST_SEQUENCE}")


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


def _segments(times_s: np.ndarray, rng: np.random.Generator, shortest_s: float, longest_s: float) -> np.ndarray:
    """(N,) segment index of each time: consecutive segments of random length."""
    edges = [times_s[0]]
    while edges[-1] < times_s[-1]:
        edges.append(edges[-1] + rng.uniform(shortest_s, longest_s))
    return np.searchsorted(np.array(edges[1:]), times_s, side="right")


def _segment_commands(character: str, count: int, preset: MotionPreset, rng: np.random.Generator) -> tuple[np.ndarray, ...]:
    """Per segment: direction (rad, body frame, 0 = forward), speed (m/s) and yaw rate (rad/s)."""
    top_speed, top_turn = preset.speed_mps, np.radians(preset.turn_rate_dps)
    moving = rng.random(count) > (0.7 if character == "hovering" else 0.2)
    speed = np.where(moving, rng.uniform(0.05, top_speed if character != "hovering" else 0.15, count), 0.0)
    if character == "lateral":
        direction = rng.choice([-0.5, 0.5], count) * np.pi + rng.normal(0.0, np.radians(15.0), count)
    elif character == "backwards":
        direction = np.pi + rng.normal(0.0, np.radians(20.0), count)
    else:
        direction = rng.uniform(-np.pi, np.pi, count)
    turning = rng.random(count) < {"hovering": 0.8, "mixed": 0.5}.get(character, 0.2)
    yaw_rate = np.where(turning, rng.uniform(-top_turn, top_turn, count), rng.normal(0.0, 0.1 * top_turn, count))
    return direction, speed, yaw_rate


def _along_heading(heading: np.ndarray, body_velocity: np.ndarray) -> np.ndarray:
    """(N, 2) world-frame horizontal velocity of (N, 2) body-frame velocity (x forward, y left) at (N,) headings."""
    cos, sin = np.cos(heading), np.sin(heading)
    return np.column_stack([cos * body_velocity[:, 0] - sin * body_velocity[:, 1], sin * body_velocity[:, 0] + cos * body_velocity[:, 1]])


def random_motion_trajectory(preset: MotionPreset, duration_s: float, rng: np.random.Generator) -> SplineTrajectory:
    """A random ROV-like trajectory over ``[0, duration_s]``: segments of 1.5-5 s, each with its own
    direction relative to the heading, speed (0 = hovering) and yaw rate, blended smoothly (starts
    and stops take about a second); altitude changes, roll/pitch wobble and jolts on top."""
    dt = 1.0 / KNOT_RATE_HZ
    t = np.arange(0.0, duration_s + dt, dt)
    segment = _segments(t, rng, 1.5, 5.0)
    direction, speed, yaw_rate = (c[segment] for c in _segment_commands(preset.character, segment.max() + 1, preset, rng))
    smooth = 0.35 * KNOT_RATE_HZ  # Gaussian blend of the commands, in knots
    body_velocity = gaussian_filter1d(speed[:, None] * np.column_stack([np.cos(direction), np.sin(direction)]), smooth, axis=0)
    heading = rng.uniform(-np.pi, np.pi) + np.cumsum(gaussian_filter1d(yaw_rate, smooth)) * dt
    world_velocity = _along_heading(heading, body_velocity)
    low, high = preset.altitude_m
    altitude = low + (high - low) * 0.5 * (1.0 + np.tanh(smooth_noise(t, rng, 0.05)))
    positions = np.column_stack([np.cumsum(world_velocity, axis=0) * dt, altitude])
    positions += _jolts(t, rng, preset.jolts_per_min, preset.jolt_m, 3)
    positions[:, 2] = np.clip(positions[:, 2], 0.8 * low, None)
    tilt = np.radians(preset.tilt_deg)
    attitude = np.column_stack([heading, tilt * smooth_noise(t, rng, 0.3), tilt * smooth_noise(t, rng, 0.3)])
    attitude += _jolts(t, rng, preset.jolts_per_min, np.radians(preset.jolt_deg), 3)
    return SplineTrajectory(t, positions, attitude)


def ou_process(times_s: np.ndarray, rng: np.random.Generator, tau_s: float, std: float, dims: int = 1, smooth_s: float = 0.4) -> np.ndarray:
    """(N, dims) Ornstein-Uhlenbeck process (time constant ``tau_s``, stationary standard deviation
    ``std``, started from its stationary law), smoothed by a Gaussian of ``smooth_s`` so that its
    derivative is continuous (an IMU reads the acceleration)."""
    dt = float(times_s[1] - times_s[0])
    decay = np.exp(-dt / tau_s)
    shocks = rng.normal(0.0, std * np.sqrt(1.0 - decay**2), (len(times_s), dims))
    shocks[0] = rng.normal(0.0, std, dims)
    return gaussian_filter1d(lfilter([1.0], [1.0, -decay], shocks, axis=0), smooth_s / dt, axis=0, mode="nearest")


def _family_commands(family: str, t: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """(N, 2) body-frame velocity (x forward, y left; m/s) and (N,) yaw rate (rad/s) of one smooth family."""
    deg = np.radians
    if family == "cruise":  # 0.1-0.8 m/s ahead, varying speed, sideslip and yaw
        velocity = np.array([rng.uniform(0.1, 0.8), 0.0]) + ou_process(t, rng, rng.uniform(2, 6), 0.12, 2)
        yaw_rate = ou_process(t, rng, rng.uniform(1, 4), deg(rng.uniform(5, 25)))[:, 0]
    elif family == "back_and_forth":  # along one body direction, period 3-12 s, amplitude 0.1-0.5 m/s
        direction = rng.uniform(-np.pi, np.pi)
        phase = 2 * np.pi * t / rng.uniform(3, 12) + rng.uniform(0, 2 * np.pi)
        speed = rng.uniform(0.1, 0.5) * np.sin(phase) * (1.0 + 0.2 * ou_process(t, rng, 5.0, 1.0)[:, 0])
        velocity = speed[:, None] * np.array([np.cos(direction), np.sin(direction)]) + ou_process(t, rng, 3.0, 0.02, 2)
        yaw_rate = ou_process(t, rng, 3.0, deg(rng.uniform(1, 5)))[:, 0]
    elif family == "circling":  # 0.15-0.6 m/s ahead at 8-30 deg/s either way
        velocity = np.array([rng.uniform(0.15, 0.6), 0.0]) + ou_process(t, rng, 4.0, 0.05, 2)
        yaw_rate = rng.choice([-1.0, 1.0]) * deg(rng.uniform(8, 30)) * (1.0 + 0.2 * ou_process(t, rng, 4.0, 1.0)[:, 0])
    elif family == "drift":  # slow (about 0.03-0.15 m/s), the velocity and yaw rate ever changing
        velocity = ou_process(t, rng, rng.uniform(8, 20), rng.uniform(0.03, 0.15), 2)
        yaw_rate = ou_process(t, rng, rng.uniform(5, 10), deg(rng.uniform(3, 10)))[:, 0]
    elif family == "hover_turns":  # station keeping (1-4 cm/s of wander) with quick turns
        velocity = ou_process(t, rng, rng.uniform(2, 5), rng.uniform(0.01, 0.04), 2)
        yaw_rate = ou_process(t, rng, rng.uniform(1, 3), deg(rng.uniform(10, 30)))[:, 0]
    else:
        raise ValueError(f"unknown smooth family {family!r}; known: {SMOOTH_FAMILIES}")
    return velocity, yaw_rate


def smooth_family_trajectory(preset: MotionPreset, duration_s: float, rng: np.random.Generator) -> SplineTrajectory:
    """A smooth trajectory of family ``preset.character`` (:data:`SMOOTH_FAMILIES`) over
    ``[0, duration_s]``: body velocity and yaw rate from :func:`_family_commands`, integrated along
    the heading; altitude changes and roll/pitch wobble on top."""
    dt = 1.0 / KNOT_RATE_HZ
    t = np.arange(0.0, duration_s + dt, dt)
    body_velocity, yaw_rate = _family_commands(preset.character, t, rng)
    heading = rng.uniform(-np.pi, np.pi) + np.cumsum(yaw_rate) * dt
    world_velocity = _along_heading(heading, body_velocity)
    low, high = preset.altitude_m
    altitude = low + (high - low) * 0.5 * (1.0 + np.tanh(smooth_noise(t, rng, 0.05)))
    positions = np.column_stack([np.cumsum(world_velocity, axis=0) * dt, altitude])
    tilt = np.radians(preset.tilt_deg)
    attitude = np.column_stack([heading, tilt * smooth_noise(t, rng, 0.3), tilt * smooth_noise(t, rng, 0.3)])
    return SplineTrajectory(t, positions, attitude)


def motion_trajectory(preset: MotionPreset, duration_s: float, rng: np.random.Generator) -> SplineTrajectory:
    """The trajectory of a preset: a survey (h01-h07), randomised motion or a smooth family."""
    if preset.character == "survey":
        return preset_trajectory(preset, duration_s, rng)
    if preset.character in SMOOTH_FAMILIES:
        return smooth_family_trajectory(preset, duration_s, rng)
    return random_motion_trajectory(preset, duration_s, rng)
