"""The EuRoC ASL layout (``mav0/cam0``, ``mav0/imu0``, ``mav0/state_groundtruth_estimate0``), written
from an AQUALOC sequence so that ORB-SLAM3's EuRoC examples, OpenVINS or VINS-Mono run on it.

One clock: camera stamps move onto the IMU clock (Kalibr's ``t_imu = t_cam + timeshift_cam_imu``),
frames are named by that stamp. ``T_BS`` is each sensor's pose in the body (IMU) frame; the ground
truth is the body's pose at the measured frames.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import yaml

from duvio import geometry
from duvio.data import aqualoc
from duvio.data.aqualoc import ImageIndex, SequenceFiles
from duvio.errors import write_bytes_atomic, write_text_atomic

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
