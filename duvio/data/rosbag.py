"""ROS 1 bags (the pure-Python ``rosbags`` package): a sequence written as ``sensor_msgs/Image`` and
``sensor_msgs/Imu`` messages, and a bag of camera and IMU messages read into the AQUALOC layout.

Topics follow EuRoC's bags (``/cam0/image_raw``, ``/imu0``); stamps are on the IMU clock, as in
:mod:`duvio.data.euroc`. A bag holds no calibration and no ground truth: an imported sequence gets
its frames, their CSV and the IMU CSV, and needs the site's calibration and ground-truth files beside
them before :func:`duvio.data.sync.load_sequence` can read it.
"""

from __future__ import annotations

import functools
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from duvio.data import aqualoc
from duvio.data.aqualoc import ImageIndex, SequenceFiles, Site
from duvio.data.euroc import camera_timestamps
from duvio.errors import DataFormatError, atomic_path, require_extra, write_bytes_atomic

IMAGE_TOPIC = "/cam0/image_raw"
IMU_TOPIC = "/imu0"
IMAGE, IMU = "sensor_msgs/msg/Image", "sensor_msgs/msg/Imu"


@functools.cache
def _rosbags():
    """The ``rosbags`` package (the ``ros`` extra): its ROS 1 reader and writer and a Noetic type store."""
    rosbag1 = require_extra("rosbags.rosbag1", "ros", "reading and writing ROS bags")
    typesys = require_extra("rosbags.typesys", "ros", "reading and writing ROS bags")
    return rosbag1, typesys.get_typestore(typesys.Stores.ROS1_NOETIC)


def _header(stamp_ns: int, seq: int, frame_id: str):
    types = _rosbags()[1]
    time = types.types["builtin_interfaces/msg/Time"](sec=int(stamp_ns // 1_000_000_000), nanosec=int(stamp_ns % 1_000_000_000))
    return types.types["std_msgs/msg/Header"](seq=seq, stamp=time, frame_id=frame_id)


def _image_message(stamp_ns: int, seq: int, pixels: np.ndarray):
    types = _rosbags()[1]
    height, width = pixels.shape
    return types.types[IMAGE](header=_header(stamp_ns, seq, "cam0"), height=height, width=width, encoding="mono8",
                              is_bigendian=0, step=width, data=np.ascontiguousarray(pixels).ravel())


def _imu_message(stamp_ns: int, seq: int, gyro: np.ndarray, accel: np.ndarray):
    types = _rosbags()[1]
    vector = types.types["geometry_msgs/msg/Vector3"]
    unknown = np.zeros(9)
    unknown[0] = -1.0  # REP 145: no orientation estimate
    return types.types[IMU](
        header=_header(stamp_ns, seq, "imu0"), orientation=types.types["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        orientation_covariance=unknown, angular_velocity=vector(x=gyro[0], y=gyro[1], z=gyro[2]),
        angular_velocity_covariance=np.zeros(9), linear_acceleration=vector(x=accel[0], y=accel[1], z=accel[2]),
        linear_acceleration_covariance=np.zeros(9),
    )


def write_bag(target: Path, files: SequenceFiles, images: ImageIndex, pngs: Iterator[tuple[int, bytes]]) -> None:
    """Writes one sequence as a ROS 1 bag (atomically), frames from ``pngs`` (``(row, PNG bytes)``), in time order."""
    calibration = aqualoc.read_calibration(files.camera_yaml, files.imu_camera_yaml)
    imu = aqualoc.read_imu_csv(files.imu_csv)
    stamps = camera_timestamps(images, calibration)
    rosbag1, types = _rosbags()
    with atomic_path(target) as tmp, rosbag1.Writer(tmp) as writer:
        camera = writer.add_connection(IMAGE_TOPIC, IMAGE, typestore=types)
        inertial = writer.add_connection(IMU_TOPIC, IMU, typestore=types)
        k = 0

        def imu_until(stamp_ns: float) -> None:
            nonlocal k
            while k < len(imu.timestamps_ns) and imu.timestamps_ns[k] <= stamp_ns:
                t = int(imu.timestamps_ns[k])
                writer.write(inertial, t, types.serialize_ros1(_imu_message(t, k, imu.gyro[k], imu.accel[k]), IMU))
                k += 1

        for row, png in pngs:
            imu_until(stamps[row])
            pixels = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_GRAYSCALE)
            writer.write(camera, int(stamps[row]), types.serialize_ros1(_image_message(int(stamps[row]), row, pixels), IMAGE))
        imu_until(np.inf)


def _topic(reader, msgtype: str, name: str | None, path: Path) -> str:
    """The topic of ``msgtype``: the one named, or the only one in the bag."""
    topics = sorted({c.topic for c in reader.connections if c.msgtype == msgtype})
    if name is not None:
        if name not in topics:
            raise DataFormatError(f"{path}: no {msgtype} topic {name!r}; its {msgtype} topics: {topics}")
        return name
    if len(topics) != 1:
        raise DataFormatError(f"{path}: {len(topics)} {msgtype} topics {topics}: name the one to read")
    return topics[0]


def _stamp(message) -> int:
    return int(message.header.stamp.sec) * 1_000_000_000 + int(message.header.stamp.nanosec)


def import_bag(
    bag: Path, out_dir: Path, number: int, site: Site = aqualoc.HARBOR, image_topic: str | None = None, imu_topic: str | None = None
) -> Path:
    """Writes a bag's camera frames and IMU samples as sequence ``number`` of the AQUALOC layout.

    Topics are found by message type unless named. Frames (``mono8`` or ``bgr8``/``rgb8``, turned to
    grayscale) become ``frame000000.png``...; stamps come from the message headers.

    Returns:
        The sequence's ``raw_data`` folder.
    """
    bag = Path(bag)
    if not bag.is_file():
        raise DataFormatError(f"{bag}: bag not found")
    raw = Path(out_dir) / site.folder / site.raw_archive_folder(number) / "raw_data"
    rosbag1, types = _rosbags()
    with rosbag1.Reader(bag) as reader:
        topics = {IMAGE: _topic(reader, IMAGE, image_topic, bag), IMU: _topic(reader, IMU, imu_topic, bag)}
        frames, samples = [], []
        image_dir = raw / site.images_folder(number)
        image_dir.mkdir(parents=True, exist_ok=True)
        wanted = [c for c in reader.connections if c.topic in topics.values()]
        for connection, _, data in reader.messages(connections=wanted):
            message = types.deserialize_ros1(data, connection.msgtype)
            if connection.msgtype == IMU:
                g, a = message.angular_velocity, message.linear_acceleration
                samples.append((_stamp(message), (g.x, g.y, g.z, a.x, a.y, a.z)))
                continue
            channels = 1 if message.encoding == "mono8" else 3
            pixels = np.asarray(message.data, dtype=np.uint8).reshape(message.height, message.step)[:, : message.width * channels]
            if message.encoding in ("bgr8", "rgb8"):
                code = cv2.COLOR_BGR2GRAY if message.encoding == "bgr8" else cv2.COLOR_RGB2GRAY
                pixels = cv2.cvtColor(pixels.reshape(message.height, message.width, 3), code)
            elif message.encoding != "mono8":
                raise DataFormatError(f"{bag}: {topics[IMAGE]} has encoding {message.encoding!r}; mono8, bgr8 and rgb8 are read")
            name = f"frame{len(frames):06d}.png"
            _, png = cv2.imencode(".png", pixels, [cv2.IMWRITE_PNG_COMPRESSION, 3])
            write_bytes_atomic(image_dir / name, png.tobytes())
            frames.append((_stamp(message), name))
    if len(frames) < 2 or len(samples) < 2:
        raise DataFormatError(f"{bag}: {len(frames)} frames on {topics[IMAGE]} and {len(samples)} IMU samples on {topics[IMU]}: too few")
    aqualoc.write_image_csv(raw / site.image_csv(number), np.array([t for t, _ in frames]), [n for _, n in frames])
    values = np.array([v for _, v in samples])
    aqualoc.write_imu_csv(raw / site.imu_csv(number), np.array([t for t, _ in samples], dtype=np.int64), values[:, :3], values[:, 3:])
    return raw
