"""Physical consistency of the synthetic generator: IMU, trajectory and images agree."""

import hashlib
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from duvio import geometry
from duvio.data.aqualoc import HARBOR, HARBOR_CALIBRATION
from duvio.data.sync import IMU_INTERVALS_PER_FRAME, load_sequence
from duvio.data.trajectory_files import write_tum
from duvio.errors import DataFormatError
from duvio.inertial import strapdown
from duvio.synth.generator import TRUTH_FOLDER, generate_dataset, recorded_seabed_look
from duvio.synth.render import FisheyeCamera, render_frame
from duvio.synth.seabed import SEABEDS, Seabed
from duvio.synth.trajectory import (
    R_BODY_CAMERA,
    SMOOTH_FAMILIES,
    get_preset,
    motion_trajectory,
    ou_process,
    random_motion_preset,
)
from tests.conftest import T_CI, imu_state, read_sensor_csv


def _integration_errors(root: Path, generated, number: int, remove_biases: bool) -> tuple[float, float]:
    """Integrates the synchronised IMU between consecutive ground-truth frames from the true state."""
    sequence = load_sequence(root, number)
    truth = generated[number]
    base = truth.base_ns
    grid_s = (sequence.imu_timestamps_ns - base) / 1e9
    imu = sequence.imu.copy()
    if remove_biases:
        stamps, biases = read_sensor_csv(root / TRUTH_FOLDER / f"harbor_sequence_{number:02d}_imu_biases.csv", 6)
        imu -= np.stack([np.interp(grid_s, (stamps - base) / 1e9, biases[:, c]) for c in range(6)], axis=1)
    gt_frames = np.flatnonzero(sequence.has_groundtruth)
    pairs = [(i, j) for i, j in zip(gt_frames[:-1], gt_frames[1:]) if j - i == HARBOR.gt_every]
    worst_t, worst_r = 0.0, 0.0
    for i, j in pairs:
        samples = slice(IMU_INTERVALS_PER_FRAME * i, IMU_INTERVALS_PER_FRAME * j + 1)
        states = strapdown(grid_s[samples], imu[samples, :3], imu[samples, 3:], imu_state(truth.trajectory, grid_s[samples][0]))
        end_imu = geometry.make_pose(states.rotation[-1], states.position[-1])
        end_camera = end_imu @ geometry.invert_pose(T_CI)
        estimated = geometry.relative_pose(sequence.poses[i], end_camera)
        reference = geometry.relative_pose(sequence.poses[i], sequence.poses[j])
        error = geometry.relative_pose(reference, estimated)
        worst_t = max(worst_t, float(np.linalg.norm(error[:3, 3])))
        worst_r = max(worst_r, float(np.degrees(Rotation.from_matrix(error[:3, :3]).magnitude())))
    return worst_t, worst_r


def test_integrated_exact_imu_reproduces_groundtruth_motion(noise_free_dataset):
    root, generated = noise_free_dataset
    for number in (1, 7):
        translation, rotation = _integration_errors(root, generated, number, remove_biases=False)
        assert translation < 1e-3, f"h0{number}: {translation * 1000:.2f} mm over 5 frames"
        assert rotation < 0.02, f"h0{number}: {rotation:.4f} deg over 5 frames"


def test_gyro_rotations_of_exact_imu_chain_to_the_groundtruth_rotation(noise_free_dataset):
    root, _ = noise_free_dataset
    sequence = load_sequence(root, 7)
    steps = geometry.vector_to_pose(np.hstack([np.zeros_like(sequence.gyro_rotations()), sequence.gyro_rotations()]))
    gt_frames = np.flatnonzero(sequence.has_groundtruth)
    worst = 0.0
    for i, j in zip(gt_frames[:-1], gt_frames[1:]):
        estimated = np.linalg.multi_dot([np.eye(4), *steps[i:j]])[:3, :3]
        reference = geometry.relative_pose(sequence.poses[i], sequence.poses[j])[:3, :3]
        worst = max(worst, float(np.degrees(Rotation.from_matrix(reference.T @ estimated).magnitude())))
    assert worst < 0.02, f"{worst:.4f} deg between ground-truth frames"


@pytest.mark.parametrize("number", [8, 9, 10, 11])
def test_randomised_motion_imu_reproduces_groundtruth_motion(random_motion_dataset, number):
    root, generated = random_motion_dataset
    translation, rotation = _integration_errors(root, generated, number, remove_biases=False)
    assert translation < 1e-3, f"sequence {number}: {translation * 1000:.2f} mm over 5 frames"
    assert rotation < 0.02, f"sequence {number}: {rotation:.4f} deg over 5 frames"


def _camera_motion(number: int | str, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) camera-frame velocity (m/s) and (N,) yaw rate (deg/s) of a minute of a preset's (or a
    character's) motion."""
    preset = random_motion_preset(number) if isinstance(number, str) else get_preset(number)
    trajectory = motion_trajectory(preset, 60.0, np.random.default_rng(seed))
    times = np.arange(1.0, 59.0, 0.05)
    steps = geometry.pose_to_vector(geometry.consecutive_relative_poses(trajectory.poses(times)))
    yaw = np.degrees(trajectory.kinematics(times).angular_velocity_camera[:, 2])
    return steps[:, geometry.TRANSLATION] * 20.0, yaw


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_randomised_motion_has_the_character_it_is_named_after(seed):
    lateral, _ = _camera_motion(8, seed)
    assert np.abs(lateral[:, 1]).mean() > 2 * np.abs(lateral[:, 0]).mean()  # camera y is the body's side
    backwards, _ = _camera_motion(9, seed)
    assert backwards[:, 0].mean() < -0.1 and np.abs(backwards[:, 0]).mean() > 2 * np.abs(backwards[:, 1]).mean()
    hovering, yaw = _camera_motion(10, seed)
    assert np.linalg.norm(hovering, axis=1).mean() < 0.15 and np.abs(yaw).mean() > 3.0
    mixed, _ = _camera_motion(11, seed)
    speed = np.linalg.norm(mixed, axis=1)
    assert speed.max() > 0.3 and speed.max() < 0.9
    heading = np.degrees(np.arctan2(mixed[speed > 0.1, 1], mixed[speed > 0.1, 0]))
    assert np.histogram(heading, bins=4, range=(-180, 180))[0].min() > 0  # forward, sideways and backwards


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_smooth_families_move_as_they_are_named(seed):
    cruise, _ = _camera_motion("cruise", seed)
    assert cruise[:, 0].mean() > 0.05 and np.linalg.norm(cruise, axis=1).max() < 1.5
    to_and_fro, _ = _camera_motion("back_and_forth", seed)
    axis = np.linalg.svd(to_and_fro[:, :2], full_matrices=False)[2][0]
    along = to_and_fro[:, :2] @ axis
    assert np.count_nonzero(np.diff(np.sign(along)) != 0) >= 8  # a period of 12 s at most: 10 reversals a minute
    assert np.abs(along.sum()) < 0.25 * np.abs(along).sum()  # it comes back
    _, circling = _camera_motion("circling", seed)
    assert np.abs(circling.sum() * 0.05) > 360.0 and np.mean(np.sign(circling) == np.sign(circling.sum())) > 0.95
    drift, drift_yaw = _camera_motion("drift", seed)
    acceleration = np.linalg.norm(np.diff(drift, axis=0), axis=1) * 20.0
    assert np.linalg.norm(drift, axis=1).mean() < 0.3 and np.median(acceleration) > 1e-3 and np.abs(drift_yaw).mean() > 1.0
    hover, hover_yaw = _camera_motion("hover_turns", seed)
    assert np.linalg.norm(hover, axis=1).mean() < 0.08 and np.abs(hover_yaw).mean() > 5.0


def test_an_ou_process_has_its_stationary_spread_and_correlation_time():
    times = np.arange(0.0, 4000.0, 0.05)
    x = ou_process(times, np.random.default_rng(0), tau_s=2.0, std=0.3, dims=2, smooth_s=0.05)
    lag = 40  # 2 s = tau: correlation exp(-1)
    correlation = np.mean(x[:-lag] * x[lag:]) / np.mean(x * x)
    assert x.std() == pytest.approx(0.3, rel=0.05) and correlation == pytest.approx(np.exp(-1.0), abs=0.03)
    smoothed = ou_process(times, np.random.default_rng(0), tau_s=2.0, std=0.3, smooth_s=0.4)
    assert np.abs(np.diff(smoothed[:, 0])).max() < 0.3 * np.abs(np.diff(x[:, 0])).max()  # its derivative is tamed


def test_survey_and_randomised_presets_by_number():
    assert get_preset(1).character == "survey" and get_preset(7).character == "survey"
    assert [get_preset(n).character for n in (8, 9, 10, 11, 34)] == ["lateral", "backwards", "hovering", "mixed", "mixed"]
    assert [get_preset(n).character for n in range(35, 40)] == list(SMOOTH_FAMILIES)
    assert [get_preset(n).character for n in range(90, 95)] == list(SMOOTH_FAMILIES)
    with pytest.raises(ValueError, match="1-99"):
        get_preset(100)


def test_integrated_noisy_imu_with_biases_removed_reproduces_groundtruth_motion(tiny_dataset):
    root, generated = tiny_dataset
    translation, rotation = _integration_errors(root, generated, 7, remove_biases=True)
    assert translation < 6e-3 and rotation < 0.2


def test_gravity_is_on_the_imus_minus_y_axis(tiny_dataset):
    root, _ = tiny_dataset
    mean_accel = load_sequence(root, 1).imu[:, 3:].mean(axis=0)
    assert mean_accel[1] == pytest.approx(-9.81, abs=0.3)
    assert abs(mean_accel[0]) < 1.0 and abs(mean_accel[2]) < 1.0


def test_a_seabed_point_appears_where_the_pose_projects_it():
    camera = FisheyeCamera(HARBOR_CALIBRATION)
    texel, size = 0.004, 2048
    point = np.array([0.9, 0.5, 0.0])
    rows, cols = np.mgrid[0:size, 0:size]
    spot = np.exp(-((cols * texel - point[0]) ** 2 + (rows * texel - point[1]) ** 2) / (2 * 0.015**2))
    seabed = Seabed(albedo=(0.02 + 0.9 * spot).astype(np.float32), texel_m=texel)
    body = Rotation.from_euler("ZYX", [35.0, 6.0, -4.0], degrees=True).as_matrix()
    pose = geometry.make_pose(body @ R_BODY_CAMERA, [0.4, 0.9, 1.8])
    image = render_frame(camera, seabed, pose, exposure=3.0, rng=None).astype(float)
    expected = camera.project((geometry.invert_pose(pose) @ np.append(point, 1.0))[None, :3])[0]
    assert image.max() < 255, "the spot must not saturate"
    weights = np.clip(image - 0.5 * image.max(), 0, None)
    v, u = np.mgrid[0 : image.shape[0], 0 : image.shape[1]]
    found = np.array([(u * weights).sum(), (v * weights).sum()]) / weights.sum()
    assert np.linalg.norm(found - expected) < 1.0, f"spot at {found}, pose says {expected}"


def _digest(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha1(p.read_bytes()).hexdigest() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_same_seed_same_bytes(tmp_path):
    for name, seed in (("a", 3), ("b", 3), ("c", 4)):
        generate_dataset(tmp_path / name, [2], seed=seed, num_frames=8, seabed_texels=256, progress=False)
    first, second, other = (_digest(tmp_path / n) for n in "abc")
    assert first == second and len(first) > 8
    assert first != other


def test_reuse_skips_sequences_written_with_the_same_settings(tmp_path):
    kwargs = dict(num_frames=6, seabed_texels=256, progress=False, reuse=True)
    assert [g.number for g in generate_dataset(tmp_path, [1, 2], seed=0, **kwargs)] == [1, 2]
    before = _digest(tmp_path)
    assert generate_dataset(tmp_path, [1, 2], seed=0, **kwargs) == []
    assert _digest(tmp_path) == before
    assert [g.number for g in generate_dataset(tmp_path, [2], seed=1, **kwargs)] == [2]


def _circle_tum(path: Path, altitude: np.ndarray | float, tilt_deg: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    times = np.arange(0.0, 4.0, 0.1)
    angle = 0.5 * times
    positions = np.column_stack([np.cos(angle), np.sin(angle), np.broadcast_to(altitude, times.shape)])
    body = Rotation.from_euler("ZYX", np.column_stack([angle + np.pi / 2, np.zeros_like(times), np.full_like(times, np.radians(tilt_deg))])).as_matrix()
    poses = geometry.make_pose(body @ R_BODY_CAMERA, positions)
    write_tum(path, times + 100.0, poses)
    return times + 100.0, poses


def test_external_tum_trajectory_drives_the_camera(tmp_path):
    times, poses = _circle_tum(tmp_path / "circle.tum", 2.0)
    generate_dataset(tmp_path / "out", [1], trajectory_file=tmp_path / "circle.tum", seabed_texels=256, progress=False)
    sequence = load_sequence(tmp_path / "out", 1)
    assert sequence.report.frames == int((times[-1] - times[0] - 1.0) * 20) + 1
    # The frames start 0.5 s into the trajectory; compare with the TUM poses interpolated there.
    frame_s = (sequence.timestamps_ns - sequence.timestamps_ns[0]) / 1e9 + 0.5 + (times[0])
    reference = geometry.interpolate_poses(times, poses, frame_s)
    assert np.abs(sequence.poses[:, :3, 3] - reference[:, :3, 3]).max() < 0.01


def test_tum_trajectory_below_the_seabed_is_refused(tmp_path):
    _circle_tum(tmp_path / "dive.tum", np.linspace(2.0, -0.5, 40))
    with pytest.raises(DataFormatError, match="below the seabed"):
        generate_dataset(tmp_path / "out", [1], trajectory_file=tmp_path / "dive.tum", seabed_texels=256, progress=False)


def test_tum_trajectory_looking_at_the_horizon_is_refused(tmp_path):
    _circle_tum(tmp_path / "tilted.tum", 2.0, tilt_deg=70.0)
    with pytest.raises(DataFormatError, match="out of view"):
        generate_dataset(tmp_path / "out", [1], trajectory_file=tmp_path / "tilted.tum", seabed_texels=256, progress=False)


def test_auxiliary_sensors_are_written(tiny_dataset):
    root, generated = tiny_dataset
    raw = root / HARBOR.raw_archive_folder(1) / "raw_data"
    _, mag = read_sensor_csv(raw / HARBOR.mag_csv(1), 3)
    _, depth = read_sensor_csv(raw / HARBOR.depth_csv(1), 1)
    assert np.linalg.norm(mag, axis=1).mean() == pytest.approx(np.hypot(21.0, 42.0), rel=0.05)
    altitude = generated[1].trajectory.kinematics(generated[1].frame_times_s).position[:, 2]
    assert 6.5 - altitude.max() - 0.1 < depth.mean() < 6.5 - altitude.min() + 0.1


def test_the_held_out_rubble_look_is_another_seabed_with_the_same_motion_and_imu(tmp_path):
    kwargs = dict(num_frames=6, seabed_texels=256, progress=False)
    generate_dataset(tmp_path / "harbor", [1], seed=0, **kwargs)
    generate_dataset(tmp_path / "rubble", [1], seed=0, seabed_look="rubble", **kwargs)
    harbor, rubble = (_digest(tmp_path / name / "Harbor_sites_sequences") for name in ("harbor", "rubble"))
    frames = [k for k in harbor if k.endswith(".png")]
    assert len(frames) == 6 and all(harbor[k] != rubble[k] for k in frames)
    assert {k: v for k, v in harbor.items() if k not in frames and "settings" not in k} == {
        k: v for k, v in rubble.items() if k not in frames and "settings" not in k
    }  # same trajectory, IMU, ground truth and calibration: only the seabed differs
    stamp = next((tmp_path / "rubble" / "Harbor_sites_sequences" / TRUTH_FOLDER).glob("*_settings.json")).read_text()
    assert '"seabed_look": "rubble"' in stamp
    # sequences a command adds to a dataset later take its look
    assert recorded_seabed_look(tmp_path / "rubble") == "rubble" and recorded_seabed_look(tmp_path / "harbor") == "harbor"
    generate_dataset(tmp_path / "rubble", [2], seed=0, **kwargs)  # written as harbor into a rubble dataset
    with pytest.raises(DataFormatError, match=r"different seabed looks \['harbor', 'rubble'\]"):
        recorded_seabed_look(tmp_path / "rubble")
    with pytest.raises(ValueError, match="unknown seabed_look 'coral'; known: \\['harbor', 'rubble'\\]"):
        generate_dataset(tmp_path / "coral", [1], seabed_look="coral", **kwargs)
    assert not (tmp_path / "coral").exists()


def test_the_rubble_tile_differs_from_the_harbor_tile_in_its_statistics():
    harbor, rubble = (SEABEDS[name](np.random.default_rng(0), size=512).albedo for name in ("harbor", "rubble"))
    assert rubble.mean() < harbor.mean() - 0.05  # darker silt
    assert rubble.std() > 1.2 * harbor.std()  # cobbles and weed: more contrast than sand
