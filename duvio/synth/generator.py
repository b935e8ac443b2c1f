"""The synthetic harbor dataset: sequences written in exactly the AQUALOC layout and file names."""

from __future__ import annotations

import hashlib
import json
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from duvio import geometry
from duvio.data import aqualoc
from duvio.data.aqualoc import HARBOR, HARBOR_CALIBRATION, HARBOR_IMU_NOISE, Calibration
from duvio.data.trajectory_files import read_tum
from duvio.errors import DataFormatError, write_bytes_atomic, write_text_atomic
from duvio.synth.imu import ImuSamples, simulate_imu
from duvio.synth.render import FisheyeCamera, exposure_for_altitude, render_frame
from duvio.synth.seabed import SEABEDS
from duvio.synth.trajectory import (
    MotionPreset,
    SplineTrajectory,
    get_preset,
    motion_trajectory,
)

CAMERA_RATE_HZ = 20.0
IMU_RATE_HZ = 200.0
MAG_RATE_HZ = 50.0
DEPTH_RATE_HZ = 10.0
MARGIN_S = 0.5
"""IMU recorded before the first and after the last frame."""
MIN_ALTITUDE_M = 0.1
SEABED_DEPTH_M = 6.5
EARTH_FIELD_UT = np.array([21.0, 0.0, -42.0])
OLD_GT_SCALE = 0.7
"""The old (non-``new_``) AQUALOC ground truth has a scale about 30 % off; ours mimics that."""
BASE_EPOCH_NS = 1_528_000_000 * 10**9
AUTO_EXPOSURE_TAU_S = 0.7
TRUTH_FOLDER = "synthetic_truth"
"""Beside the AQUALOC folders: what only a simulator knows (IMU biases, generation settings)."""
TRUTH_HEADER = "#timestamp [ns],b_w_x,b_w_y,b_w_z,b_a_x,b_a_y,b_a_z"
GENERATOR_VERSION = 1
"""Bump when the generator's output changes, so that reused datasets are rebuilt."""

@dataclass(frozen=True)
class GeneratedSequence:
    """What the generator knows about a sequence it wrote (the truth behind the files).

    Attributes:
        number: sequence number.
        trajectory: the continuous camera trajectory (physical time = IMU clock, seconds).
        frame_times_s: (N,) physical capture times of the frames.
        imu_times_s: (M,) IMU sample times.
        imu: the simulated readings, biases included.
        base_ns: the IMU clock's zero in ns; a camera stamp is ``base_ns + (t - shift) * 1e9``.
        seconds: wall time spent.
    """

    number: int
    trajectory: SplineTrajectory
    frame_times_s: np.ndarray
    imu_times_s: np.ndarray
    imu: ImuSamples
    base_ns: int
    seconds: float


def _rng(seed: int, *keys: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence([seed, *keys]))


def _jittered_times(start: float, count: int, rate: float, jitter_s: float, rng: np.random.Generator) -> np.ndarray:
    return start + np.arange(count) / rate + rng.normal(0.0, jitter_s, count)


def check_trajectory(trajectory: SplineTrajectory, camera: FisheyeCamera, frame_times: np.ndarray, imu_times: np.ndarray) -> None:
    """Refuses a trajectory that goes below the seabed or lets it leave the view."""
    all_times = np.concatenate([imu_times, frame_times])
    heights = trajectory.kinematics(all_times).position[:, 2]
    low = int(np.argmin(heights))
    if heights[low] <= MIN_ALTITUDE_M:
        raise DataFormatError(
            f"trajectory goes below the seabed: z = {heights[low]:.3f} m at t = {all_times[low]:.3f} s "
            f"(the seabed is z = 0, world z up; the camera must stay above {MIN_ALTITUDE_M} m)"
        )
    rotations = trajectory.kinematics(frame_times).rotation
    border_down = np.einsum("nj,bj->nb", rotations[:, 2, :], camera.border_rays).max(axis=1)
    bad = np.flatnonzero(border_down >= -1e-3)
    if bad.size:
        k = bad[0]
        tilt = np.degrees(np.arccos(np.clip(-rotations[k, 2, 2], -1, 1)))
        raise DataFormatError(
            f"trajectory leaves the seabed out of view at frame {k} (t = {frame_times[k]:.3f} s): the optical "
            f"axis is {tilt:.1f} deg from straight down and part of the image sees no seabed"
        )


def _exposures(trajectory: SplineTrajectory, frame_times: np.ndarray, preset: MotionPreset, rng: np.random.Generator) -> np.ndarray:
    """Auto-exposure that follows the altitude with a lag, plus sudden jumps (harder sequences)."""
    kin = trajectory.kinematics(frame_times)
    centre_range = kin.position[:, 2] / np.clip(-kin.rotation[:, 2, 2], 0.2, None)
    wanted = exposure_for_altitude(centre_range)
    alpha = 1.0 - np.exp(-1.0 / (CAMERA_RATE_HZ * AUTO_EXPOSURE_TAU_S))
    exposure = np.empty_like(wanted)
    exposure[0] = wanted[0]
    for k in range(1, len(wanted)):
        exposure[k] = exposure[k - 1] + alpha * (wanted[k] - exposure[k - 1])
    duration = frame_times[-1] - frame_times[0]
    for _ in range(rng.poisson(preset.exposure_jumps_per_min * duration / 60.0)):
        start = rng.uniform(frame_times[0], frame_times[-1])
        hold = (frame_times >= start) & (frame_times < start + rng.uniform(0.5, 2.5))
        exposure[hold] *= float(np.exp(rng.normal(0.0, 0.35)))
    return exposure


def _groundtruth_frames(count: int, preset: MotionPreset, gaps: bool) -> np.ndarray:
    frames = np.arange(0, count, HARBOR.gt_every)
    if gaps and preset.gt_missing and len(frames) > preset.gt_missing + 4:
        start = int(0.4 * len(frames))
        frames = np.delete(frames, np.arange(start, start + preset.gt_missing))
    return frames


def generate_sequence(
    root: Path,
    number: int,
    seed: int,
    num_frames: int | None = None,
    external: tuple[np.ndarray, np.ndarray] | None = None,
    imu_noise: bool = True,
    gt_gaps: bool = True,
    seabed_texels: int = 4096,
    workers: int = 2,
    progress: bool = True,
    seabed_look: str = "harbor",
) -> GeneratedSequence:
    """Writes one sequence under the site folder ``root``; see :func:`generate_dataset`."""
    started = time.perf_counter()
    preset = get_preset(number)
    calibration = HARBOR_CALIBRATION
    camera = FisheyeCamera(calibration)
    if external is None:
        count = num_frames or preset.frames
        span = (count - 1) / CAMERA_RATE_HZ + 2 * MARGIN_S
        trajectory = motion_trajectory(preset, span, _rng(seed, number, 1))
        t0 = 0.0
    else:
        times, poses = external
        trajectory = SplineTrajectory.from_poses(times - times[0], poses)
        span, t0 = trajectory.t_end, 0.0
        available = int(np.floor((span - 2 * MARGIN_S) * CAMERA_RATE_HZ)) + 1
        if available < 2 or (num_frames or 0) > available:
            raise DataFormatError(
                f"the trajectory spans {times[-1] - times[0]:.2f} s: room for {max(available, 0)} frames "
                f"at {CAMERA_RATE_HZ:g} Hz after {MARGIN_S} s margins, {num_frames} requested"
            )
        count = num_frames or available

    clock = _rng(seed, number, 2)
    frame_times = _jittered_times(t0 + MARGIN_S, count, CAMERA_RATE_HZ, 2e-4, clock)
    imu_count = int(np.floor(span * IMU_RATE_HZ)) + 1
    imu_times = np.clip(_jittered_times(t0, imu_count, IMU_RATE_HZ, 2e-5, clock), 0.0, span)
    check_trajectory(trajectory, camera, frame_times, imu_times)

    imu = simulate_imu(trajectory, calibration.T_cam_imu, imu_times, _rng(seed, number, 3), HARBOR_IMU_NOISE if imu_noise else None)
    seabed = SEABEDS[seabed_look](_rng(seed, number, 4), size=seabed_texels)
    poses = trajectory.poses(frame_times)
    exposures = _exposures(trajectory, frame_times, preset, _rng(seed, number, 5))

    raw = root / HARBOR.raw_archive_folder(number) / "raw_data"
    image_dir = raw / HARBOR.images_folder(number)
    image_dir.mkdir(parents=True, exist_ok=True)
    names = [f"frame{k:06d}.png" for k in range(count)]

    def write_frame(k: int) -> None:
        image = render_frame(camera, seabed, poses[k], float(exposures[k]), _rng(seed, number, 100, k))
        _, png = cv2.imencode(".png", image, [cv2.IMWRITE_PNG_COMPRESSION, 3])
        write_bytes_atomic(image_dir / names[k], png.tobytes())

    with ThreadPoolExecutor(max(1, workers)) as pool:
        jobs = pool.map(write_frame, range(count))
        for _ in tqdm(jobs, total=count, desc=f"render {HARBOR.sequence_name(number)}", disable=not progress):
            pass

    shift = calibration.timeshift_cam_imu
    imu_ns = BASE_EPOCH_NS + np.round(imu_times * 1e9).astype(np.int64)
    camera_ns = BASE_EPOCH_NS + np.round((frame_times - shift) * 1e9).astype(np.int64)
    aqualoc.write_imu_csv(raw / HARBOR.imu_csv(number), imu_ns, imu.gyro, imu.accel)
    _write_aux_sensors(raw, number, trajectory, calibration, span, seed)
    _write_truth(root, number, imu_ns, imu)
    gt_frames = _groundtruth_frames(count, preset, gt_gaps)
    gt_quat = geometry.quaternions_from_poses(poses[gt_frames])
    gt_dir = root / HARBOR.groundtruth_folder
    aqualoc.write_groundtruth(gt_dir / HARBOR.groundtruth_file(number), gt_frames, poses[gt_frames, :3, 3], gt_quat)
    aqualoc.write_groundtruth(
        gt_dir / HARBOR.groundtruth_file(number, new=False), gt_frames, OLD_GT_SCALE * poses[gt_frames, :3, 3], gt_quat
    )
    aqualoc.write_image_csv(raw / HARBOR.image_csv(number), camera_ns, names)  # last: marks the sequence complete
    return GeneratedSequence(number, trajectory, frame_times, imu_times, imu, BASE_EPOCH_NS, time.perf_counter() - started)


def _write_aux_sensors(raw: Path, number: int, trajectory: SplineTrajectory, calibration: Calibration, span: float, seed: int) -> None:
    rng = _rng(seed, number, 6)
    mag_t = np.arange(0.0, span, 1.0 / MAG_RATE_HZ)
    r_wi = trajectory.kinematics(mag_t).rotation @ calibration.T_cam_imu[:3, :3]
    field = np.einsum("nji,j->ni", r_wi, EARTH_FIELD_UT) + rng.normal(0.0, 0.3, (len(mag_t), 3))
    aqualoc.write_mag_csv(raw / HARBOR.mag_csv(number), BASE_EPOCH_NS + np.round(mag_t * 1e9).astype(np.int64), field)
    depth_t = np.arange(0.0, span, 1.0 / DEPTH_RATE_HZ)
    depth = SEABED_DEPTH_M - trajectory.kinematics(depth_t).position[:, 2] + rng.normal(0.0, 0.01, len(depth_t))
    aqualoc.write_depth_csv(raw / HARBOR.depth_csv(number), BASE_EPOCH_NS + np.round(depth_t * 1e9).astype(np.int64), depth)


def _write_truth(root: Path, number: int, imu_ns: np.ndarray, imu: ImuSamples) -> None:
    """IMU biases per sample, outside the AQUALOC layout (no real download has this)."""
    rows = [TRUTH_HEADER]
    for stamp, values in zip(imu_ns, np.hstack([imu.gyro_bias, imu.accel_bias])):
        rows.append(",".join([str(int(stamp)), *(f"{v:.9e}" for v in values)]))
    write_text_atomic(root / TRUTH_FOLDER / f"{HARBOR.prefix}sequence_{HARBOR.tag(number)}_imu_biases.csv", "\n".join(rows) + "\n")


def site_folder(out_dir: str | Path) -> Path:
    """The site folder ``generate_dataset`` writes: ``out_dir`` itself if it is one, else inside it."""
    out_dir = Path(out_dir)
    return out_dir if out_dir.name == HARBOR.folder else out_dir / HARBOR.folder


def made_by_duvio(root: Path) -> bool:
    """Whether the site folder ``root`` was written by this generator (its settings stamps are there)."""
    return any((root / TRUTH_FOLDER).glob("*_settings.json"))


def recorded_seabed_look(root: Path) -> str:
    """The seabed look a duvio dataset was written with (``harbor`` where its stamps have no such key),
    so that sequences added to it later match it.

    Raises:
        DataFormatError: its sequences were written with different looks.
    """
    stamps = sorted((site_folder(root) / TRUTH_FOLDER).glob("*_settings.json"))
    looks = {json.loads(p.read_text()).get("seabed_look", "harbor") for p in stamps}
    if len(looks) > 1:
        raise DataFormatError(f"{site_folder(root)}: its sequences have different seabed looks {sorted(looks)}; add sequences with duvio-synth")
    return looks.pop() if looks else "harbor"


def check_destination(root: Path, numbers: list[int]) -> None:
    """Refuses to write into a folder duvio did not make, or through a link.

    Raises:
        DataFormatError: ``root`` is not empty and has no settings stamps, or a folder to be written
            (the site folder, a sequence's, the calibration, ground-truth or truth folder) is a link.
    """
    if root.exists() and any(root.iterdir()) and not made_by_duvio(root):
        raise DataFormatError(
            f"{root}: not generated by duvio (no {TRUTH_FOLDER}/*_settings.json), so nothing is written into it; "
            "generate synthetic data into an empty or new folder (duvio-synth out_dir=..., or data.root=...)"
        )
    folders = [root, root / HARBOR.calibration_folder, root / HARBOR.groundtruth_folder, root / TRUTH_FOLDER]
    folders += [root / HARBOR.raw_archive_folder(n) for n in numbers]
    links = [str(f) for f in folders if f.is_symlink()]
    if links:
        raise DataFormatError(f"{links[0]}: is a link, and duvio never writes through links; generate into another folder")


def _write_calibration(folder: Path) -> None:
    """Writes the harbor calibration, or checks that the one there is the same."""
    files = aqualoc.calibration_files(HARBOR, HARBOR_CALIBRATION, HARBOR_IMU_NOISE)
    for name, text in files.items():
        path = folder / name
        if not path.exists():
            write_text_atomic(path, text)
        elif path.read_text() != text:
            raise DataFormatError(
                f"{path}: differs from the calibration the generator renders with; generate into a new folder"
            )


def generate_dataset(
    out_dir: Path,
    sequences: list[int],
    seed: int = 0,
    num_frames: int | None = None,
    trajectory_file: Path | None = None,
    imu_noise: bool = True,
    gt_gaps: bool = True,
    seabed_texels: int = 4096,
    workers: int = 2,
    progress: bool = True,
    reuse: bool = False,
    seabed_look: str = "harbor",
) -> list[GeneratedSequence]:
    """Writes ``out_dir/Harbor_sites_sequences`` with the requested synthetic sequences.

    Only an empty folder or one this generator made is written into (:func:`check_destination`);
    an existing calibration must be the generator's.

    Args:
        out_dir: the site folder or its parent.
        sequences: sequence numbers: 1-7 surveys of increasing difficulty, 8-99 randomised motion
            (:func:`duvio.synth.trajectory.get_preset`).
        seed: fixes every random draw: the same seed gives the same bytes.
        num_frames: frames per sequence (default: the preset's, or all a trajectory file allows).
        trajectory_file: TUM trajectory (camera-to-world, world z up, seabed z = 0) that drives the
            camera instead of the preset's motion.
        imu_noise: add white noise and random-walk biases to the IMU.
        gt_gaps: leave the presets' gaps in the ground truth.
        seabed_texels: side of the seabed tile in texels (4 mm each).
        workers: rendering threads.
        progress: show progress bars.
        reuse: skip a sequence already written with the same settings (same seed, same bytes).
        seabed_look: a name of :data:`duvio.synth.seabed.SEABEDS` (``rubble``: a look held out from training).

    Returns:
        The sequences generated now (reused ones are left out).
    """
    if seabed_look not in SEABEDS:
        raise ValueError(f"unknown seabed_look {seabed_look!r}; known: {sorted(SEABEDS)}")
    for number in sequences:
        get_preset(number)
    external = read_tum(Path(trajectory_file), min_poses=6) if trajectory_file else None
    if num_frames is not None and num_frames < 2:
        raise ValueError(f"num_frames must be at least 2, got {num_frames}")
    root = site_folder(out_dir)
    check_destination(root, sequences)
    _write_calibration(root / HARBOR.calibration_folder)
    settings = {
        "generator": GENERATOR_VERSION,
        "seed": seed,
        "num_frames": num_frames,
        "trajectory_sha1": hashlib.sha1(Path(trajectory_file).read_bytes()).hexdigest() if trajectory_file else None,
        "imu_noise": imu_noise,
        "gt_gaps": gt_gaps,
        "seabed_texels": seabed_texels,
    }
    if seabed_look != "harbor":  # harbor datasets keep the stamps (and reuse) of earlier versions
        settings["seabed_look"] = seabed_look
    generated = []
    for number in sequences:
        stamp = root / TRUTH_FOLDER / f"{HARBOR.raw_archive_folder(number)}_settings.json"
        wanted = json.dumps({**settings, "sequence": number}, indent=2, sort_keys=True)
        complete = (root / HARBOR.raw_archive_folder(number) / "raw_data" / HARBOR.image_csv(number)).is_file()
        if reuse and complete and stamp.is_file() and stamp.read_text() == wanted:
            continue
        stamp.unlink(missing_ok=True)
        generated.append(
            generate_sequence(
                root, number, seed, num_frames, external, imu_noise, gt_gaps, seabed_texels, workers, progress, seabed_look
            )
        )
        write_text_atomic(stamp, wanted)
    return generated
