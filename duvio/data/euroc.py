"""The EuRoC ASL layout (``mav0/cam0``, ``mav0/imu0``, ``mav0/state_groundtruth_estimate0``): read as a
dataset source (``data=euroc``: EuRoC, TUM-VI in its EuRoC export, users' own recordings), and
written from an AQUALOC sequence so that ORB-SLAM3's EuRoC examples, OpenVINS or VINS-Mono run on it.

One clock: camera stamps move onto the IMU clock (Kalibr's ``t_imu = t_cam + timeshift_cam_imu``),
frames are named by that stamp. ``T_BS`` is each sensor's pose in the body (IMU) frame; the ground
truth is the body's pose at the measured frames.

A EuRoC dataset folder holds one recording (``ROOT/mav0``) or several (``ROOT/<name>/mav0``),
numbered 1, 2, ... in the order of their names.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from duvio import geometry
from duvio.data import aqualoc
from duvio.data.aqualoc import (
    SequenceFiles,
    load_yaml,
    parse_floats,
    parse_timestamp,
    read_imu_csv,
    read_lines,
    unique_frames,
    yaml_key,
    yaml_numbers,
)
from duvio.data.records import Calibration, ImageIndex, PoseTrack, Recording
from duvio.data.trajectory_files import increasing_rows
from duvio.errors import DataFormatError, write_bytes_atomic, write_text_atomic

IMU_HEADER = "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]"
GROUNDTRUTH_HEADER = "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z []"


def _matrix(pose: np.ndarray) -> dict:
    return {"cols": 4, "rows": 4, "data": [float(v) for v in pose.ravel()]}


def _sensor_yaml(path: Path, comment: str, content: dict) -> None:
    text = f"# {comment}\n" + yaml.safe_dump(content, default_flow_style=None, sort_keys=False, width=1000)
    write_text_atomic(path, text)


def camera_timestamps(images: ImageIndex, calibration: aqualoc.Calibration) -> np.ndarray:
    """(N,) frame stamps on the IMU clock, ns."""
    return images.timestamps_ns + int(round(calibration.timeshift_cam_imu * 1e9))


def write_euroc(target: Path, files: SequenceFiles, images: ImageIndex, pngs: Iterator[tuple[int, bytes]]) -> None:
    """Writes ``target/mav0/...`` for one sequence, its frames taken from ``pngs`` (``(row, PNG bytes)``)."""
    calibration = aqualoc.read_calibration(files.camera_yaml, files.imu_camera_yaml)
    noise = aqualoc.read_imu_noise(files.imu_noise_yaml) if files.imu_noise_yaml else aqualoc.HARBOR_IMU_NOISE
    imu = aqualoc.read_imu_csv(files.imu_csv)
    mav0 = target / "mav0"
    stamps = camera_timestamps(images, calibration)
    (mav0 / "cam0" / "data").mkdir(parents=True, exist_ok=True)
    for row, png in pngs:
        write_bytes_atomic(mav0 / "cam0" / "data" / f"{stamps[row]}.png", png)
    write_text_atomic(mav0 / "cam0" / "data.csv", "#timestamp [ns],filename\n" + "".join(f"{t},{t}.png\n" for t in stamps))
    _sensor_yaml(mav0 / "cam0" / "sensor.yaml", f"cam0 of {files.name} (AQUALOC, Kalibr calibration)", {
        "sensor_type": "camera",
        "T_BS": _matrix(geometry.invert_pose(calibration.T_cam_imu)),
        "rate_hz": float(round(1e9 / np.median(np.diff(images.timestamps_ns)), 3)),
        "resolution": list(calibration.resolution),
        "camera_model": "pinhole",
        "intrinsics": [float(v) for v in calibration.intrinsics],
        "distortion_model": calibration.distortion_model,
        "distortion_coefficients": [float(v) for v in calibration.distortion_coeffs],
    })
    (mav0 / "imu0").mkdir(parents=True, exist_ok=True)
    rows = np.column_stack([imu.gyro, imu.accel])
    write_text_atomic(mav0 / "imu0" / "data.csv", IMU_HEADER + "\n" + "".join(
        f"{t}," + ",".join(repr(float(v)) for v in values) + "\n" for t, values in zip(imu.timestamps_ns, rows)
    ))
    _sensor_yaml(mav0 / "imu0" / "sensor.yaml", f"imu0 of {files.name} (AQUALOC)", {
        "sensor_type": "imu",
        "T_BS": _matrix(np.eye(4)),
        "rate_hz": float(noise.update_rate),
        "gyroscope_noise_density": noise.gyroscope_noise_density,
        "gyroscope_random_walk": noise.gyroscope_random_walk,
        "accelerometer_noise_density": noise.accelerometer_noise_density,
        "accelerometer_random_walk": noise.accelerometer_random_walk,
    })
    truth = aqualoc.read_groundtruth(files.groundtruth, last_frame=int(images.frame_numbers[-1]))
    rows_of = np.searchsorted(images.frame_numbers, truth.frame_numbers)
    body = geometry.poses_from_quaternions(truth.positions, truth.quat_xyzw) @ calibration.T_cam_imu  # T_wi = T_wc T_ci
    quat = geometry.quaternions_from_poses(body)
    lines = [f"{stamps[r]}," + ",".join(repr(float(v)) for v in (*p[:3, 3], q[3], q[0], q[1], q[2])) for r, p, q in zip(rows_of, body, quat)]
    (mav0 / "state_groundtruth_estimate0").mkdir(parents=True, exist_ok=True)
    write_text_atomic(mav0 / "state_groundtruth_estimate0" / "data.csv", GROUNDTRUTH_HEADER + "\n" + "\n".join(lines) + "\n")


def _rows(path: Path, min_columns: int, what: str) -> tuple[np.ndarray, np.ndarray, list[list[str]]]:
    """(stamps, line numbers, fields) of a EuRoC CSV in file order; ``#`` lines are comments, extra columns are kept."""
    stamps, line_nos, fields = [], [], []
    for line_no, line in enumerate(read_lines(path), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        row = line.split(",")
        if len(row) < min_columns:
            raise DataFormatError(f"{path}:{line_no}: expected at least {min_columns} columns ({what}), got {len(row)}")
        stamps.append(parse_timestamp(path, line_no, row[0]))
        line_nos.append(line_no)
        fields.append(row[1:])
    if len(stamps) < 2:
        raise DataFormatError(f"{path}: fewer than two rows")
    return np.array(stamps, dtype=np.int64), np.array(line_nos), fields


def read_images(cam0: Path, check_files: bool = True) -> ImageIndex:
    """``cam0/data.csv`` (``timestamp [ns],filename``) and its ``data/`` folder."""
    csv = cam0 / "data.csv"
    stamps, lines, fields = _rows(csv, 2, "timestamp, filename")
    names = [row[0].strip() for row in fields]
    keep = unique_frames(csv, stamps, names, lines)
    stamps, lines, names = stamps[keep], lines[keep], tuple(names[k] for k in keep)
    if check_files:
        missing = [(line, name) for line, name in zip(lines, names) if not (cam0 / "data" / name).is_file()]
        if missing:
            raise DataFormatError(f"{csv}:{missing[0][0]}: frame {missing[0][1]} not found in {cam0 / 'data'} ({len(missing)} missing)")
    return ImageIndex(csv, cam0 / "data", stamps, names, np.arange(len(names)))


def _sensor_pose(path: Path) -> np.ndarray:
    """A sensor's ``T_BS`` (its pose in the body frame) from its ``sensor.yaml``."""
    content = load_yaml(path)
    data = yaml_key(path, content, "T_BS.data")
    return yaml_numbers(path, data, "T_BS.data", (16,)).reshape(4, 4)


def read_camera(mav0: Path) -> Calibration:
    """The camera's calibration from ``cam0/sensor.yaml`` and ``imu0/sensor.yaml`` (one clock: no time shift)."""
    path = mav0 / "cam0" / "sensor.yaml"
    content = load_yaml(path)
    T_imu_cam = geometry.invert_pose(_sensor_pose(mav0 / "imu0" / "sensor.yaml")) @ _sensor_pose(path)
    coeffs = yaml_key(path, content, "distortion_coefficients")
    return Calibration(
        resolution=tuple(int(v) for v in yaml_numbers(path, yaml_key(path, content, "resolution"), "resolution", (2,))),
        intrinsics=yaml_numbers(path, yaml_key(path, content, "intrinsics"), "intrinsics", (4,)),
        distortion_model=str(yaml_key(path, content, "distortion_model")),
        distortion_coeffs=yaml_numbers(path, coeffs, "distortion_coefficients", (len(coeffs),)),
        T_cam_imu=geometry.invert_pose(T_imu_cam),
        timeshift_cam_imu=0.0,
    )


def read_groundtruth(mav0: Path, calibration: Calibration) -> PoseTrack:
    """``state_groundtruth_estimate0/data.csv`` (body poses; further columns such as velocity and
    biases ignored) as camera-to-world poses: ``T_wc = T_wb T_bc``."""
    path = mav0 / "state_groundtruth_estimate0" / "data.csv"
    if not path.is_file():
        position_only = mav0 / "leica0" / "data.csv"
        hint = f"; {position_only} holds positions only, which give no camera orientation" if position_only.is_file() else ""
        raise DataFormatError(f"{path}: file not found{hint}")
    stamps, lines, fields = _rows(path, 8, "timestamp, p_x, p_y, p_z, q_w, q_x, q_y, q_z")
    keep = increasing_rows(path, stamps, lines)
    stamps, lines, fields = stamps[keep], lines[keep], [fields[k] for k in keep]
    values = np.array([parse_floats(path, line, row[:7], "ground-truth") for line, row in zip(lines, fields)])
    wxyz = values[:, 3:7] / np.linalg.norm(values[:, 3:7], axis=1, keepdims=True)
    body = geometry.poses_from_quaternions(values[:, :3], wxyz[:, [1, 2, 3, 0]])
    return PoseTrack(path, stamps, body @ geometry.invert_pose(calibration.T_cam_imu))


@dataclass(frozen=True)
class EurocSource:
    """A EuRoC ASL folder as a :class:`~duvio.data.records.Source`."""

    root: Path

    def _recordings(self) -> list[Path]:
        if (self.root / "mav0").is_dir():
            return [self.root]
        if not self.root.is_dir():
            raise DataFormatError(f"{self.root}: folder not found")
        return sorted(p for p in self.root.iterdir() if (p / "mav0").is_dir())

    def available(self) -> list[int]:
        return list(range(1, len(self._recordings()) + 1))

    def _folder(self, number: int) -> Path:
        folders = self._recordings()
        if not 1 <= number <= len(folders):
            raise DataFormatError(f"{self.root}: no EuRoC recording {number} (it holds {len(folders)}: a mav0 folder, or folders with one)")
        return folders[number - 1]

    def sequence_name(self, number: int) -> str:
        return self._folder(number).name

    def read(self, number: int, check_files: bool = True) -> Recording:
        folder = self._folder(number)
        mav0 = folder / "mav0"
        calibration = read_camera(mav0)
        return Recording(folder.name, read_images(mav0 / "cam0", check_files), read_imu_csv(mav0 / "imu0" / "data.csv"),
                         read_groundtruth(mav0, calibration), calibration)
