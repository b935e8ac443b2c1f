"""The AQUALOC on-disk format: file names, headers, readers and writers, in one place.

Every reader validates what it reads and raises :class:`DataFormatError` naming the file (and the
line or key) at the first problem, so that bad input stops a command before any long work.
The synthetic generator writes through the writers below, so both sides share one definition.
"""

from __future__ import annotations

import math
import os
import re
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from duvio.data.records import (
    Calibration,
    ImageIndex,
    ImuData,
    ImuNoise,
    PoseTrack,
    Recording,
)
from duvio.data.trajectory_files import increasing_rows
from duvio.errors import DataFormatError, write_text_atomic
from duvio.geometry import make_pose, poses_from_quaternions

IMAGE_CSV_HEADER = "#timestamp [ns], frame_id"
IMU_CSV_HEADER = (
    "#timestamp [ns],w_RS_S_x [rad s^-1],w_RS_S_y [rad s^-1],w_RS_S_z [rad s^-1],"
    "a_RS_S_x [m s^-2],a_RS_S_y [m s^-2],a_RS_S_z [m s^-2]"
)
MAG_CSV_HEADER = "#timestamp [ns],m_x [uT],m_y [uT],m_z [uT]"
DEPTH_CSV_HEADER = "#timestamp [ns],depth [m]"
GROUND_TRUTH_HEADER = "# img_number tx ty tz qx qy qz qw"
FRAME_NAME = re.compile(r"^frame(\d+)\.png$")
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR"
"""How every PNG starts: the signature, then the 13-byte IHDR chunk's length and type."""
MAX_IMU_GAP_SAMPLES = 5.0
"""An IMU gap longer than this many nominal sample periods is an error."""


@dataclass(frozen=True)
class Site:
    """Names of one AQUALOC site's files.

    The archaeological site's names (no ``harbor_`` prefix, unpadded numbers) are inferred from
    the dataset description, not read off a download.
    """

    name: str
    folder: str
    prefix: str
    number_width: int
    gt_every: int

    def tag(self, number: int) -> str:
        """Sequence number as it appears in file names (``01`` for the harbor)."""
        return f"{number:0{self.number_width}d}"

    def sequence_name(self, number: int) -> str:
        """Short name used in outputs: ``h01`` for the harbor, ``a1`` for the archaeological site."""
        return f"{self.name[0]}{number:02d}" if self.number_width == 2 else f"{self.name[0]}{number}"

    def raw_archive_folder(self, number: int) -> str:
        return f"{self.prefix}sequence_{self.tag(number)}_raw_data"

    def images_folder(self, number: int) -> str:
        return f"{self.prefix}images_sequence_{self.tag(number)}"

    def image_csv(self, number: int) -> str:
        return f"{self.prefix}img_sequence_{self.tag(number)}.csv"

    def imu_csv(self, number: int) -> str:
        return f"{self.prefix}imu_sequence_{self.tag(number)}.csv"

    def mag_csv(self, number: int) -> str:
        return f"{self.prefix}mag_sequence_{self.tag(number)}.csv"

    def depth_csv(self, number: int) -> str:
        return f"{self.prefix}depth_sequence_{self.tag(number)}.csv"

    @property
    def calibration_folder(self) -> str:
        return f"{self.prefix}calibration_files"

    @property
    def groundtruth_folder(self) -> str:
        return f"{self.prefix}groundtruth_files"

    @property
    def camera_yaml(self) -> str:
        return f"{self.prefix}camera_calib.yaml"

    @property
    def imu_camera_yaml(self) -> str:
        return f"{self.prefix}imu_camera_calib.yaml"

    @property
    def imu_noise_yaml(self) -> str:
        return f"{self.prefix}imu_noises.yaml"

    def groundtruth_file(self, number: int, new: bool = True) -> str:
        return f"{'new_' if new else ''}{self.prefix}colmap_traj_sequence_{self.tag(number)}.txt"


HARBOR = Site("harbor", "Harbor_sites_sequences", "harbor_", 2, 5)
ARCHAEO = Site("archaeo", "Archaeological_site_sequences", "", 1, 20)
SITES = {site.name: site for site in (HARBOR, ARCHAEO)}


def get_site(name: str) -> Site:
    """Looks a site up by name; unknown names fail with the known ones."""
    if name not in SITES:
        raise ValueError(f"unknown AQUALOC site {name!r}; known: {sorted(SITES)}")
    return SITES[name]


# ----------------------------------------------------------------------------------------------
# Records


@dataclass(frozen=True)
class GroundTruth:
    """Ground-truth camera-to-world poses at (M,) frame numbers: positions (M, 3), quat (M, 4)."""

    path: Path
    frame_numbers: np.ndarray
    positions: np.ndarray
    quat_xyzw: np.ndarray


HARBOR_CALIBRATION = Calibration(
    resolution=(640, 512),
    intrinsics=np.array([413.326, 413.702, 305.951, 259.444]),
    distortion_model="equidistant",
    distortion_coeffs=np.array([-0.061256, -0.003797, 0.027327, -0.030296]),
    T_cam_imu=make_pose(np.array([[-1.0, 0, 0], [0, 0, 1.0], [0, 1.0, 0]]), np.array([-0.019, 0.021, -0.149])),
    timeshift_cam_imu=-0.0404,
)
"""The harbor camera's Kalibr calibration as published (SPEC §3)."""

HARBOR_IMU_NOISE = ImuNoise(
    accelerometer_noise_density=0.02,
    accelerometer_random_walk=0.001,
    gyroscope_noise_density=0.001,
    gyroscope_random_walk=5e-5,
    update_rate=200.0,
)
"""Noise densities that public AQUALOC configs use (SPEC §3), at 200 Hz."""


@dataclass(frozen=True)
class SequenceFiles:
    """Where one sequence's files are; optional files are ``None`` when absent."""

    site: Site
    number: int
    image_csv: Path
    image_dir: Path
    imu_csv: Path
    groundtruth: Path
    camera_yaml: Path
    imu_camera_yaml: Path
    imu_noise_yaml: Path | None
    mag_csv: Path | None
    depth_csv: Path | None

    @property
    def name(self) -> str:
        return self.site.sequence_name(self.number)


# ----------------------------------------------------------------------------------------------
# Locating files


def dataset_root(path: str | os.PathLike, site: Site = HARBOR) -> Path:
    """Accepts the site folder (``Harbor_sites_sequences``) or its parent; returns the site folder."""
    path = Path(path).expanduser()
    if not path.is_dir():
        raise DataFormatError(f"{path}: dataset folder does not exist")
    if (path / site.folder).is_dir():
        return path / site.folder
    return path


SEARCH_DEPTH = 4
"""Folder levels searched below the site folder (links are followed, so the bound also stops loops)."""


def _walk(root: Path, max_depth: int) -> Iterator[tuple[Path, list[str], list[str]]]:
    """``os.walk`` to ``max_depth`` levels, not into image or hidden folders; symlinked folders are
    followed like any other."""
    base_depth = len(root.parts)
    for dirpath, dirnames, filenames in os.walk(root, followlinks=True):
        here = Path(dirpath)
        yield here, list(dirnames), filenames
        if len(here.parts) - base_depth >= max_depth:
            dirnames.clear()
        dirnames[:] = sorted(d for d in dirnames if "images_sequence" not in d and not d.startswith("."))


def _find(root: Path, name: str, max_depth: int, want_dir: bool = False) -> list[Path]:
    """Finds entries called ``name`` under ``root`` (see :func:`_walk`)."""
    return [here / name for here, dirnames, filenames in _walk(root, max_depth) if name in (dirnames if want_dir else filenames)]


def _find_one(root: Path, name: str, required: bool, max_depth: int = SEARCH_DEPTH) -> Path | None:
    matches = _find(root, name, max_depth)
    if len(matches) > 1:
        raise DataFormatError(f"{root}: {name} found more than once: {[str(m) for m in matches]}")
    if not matches and required:
        raise DataFormatError(f"{root}: required file {name} not found (searched {max_depth} levels deep)")
    return matches[0] if matches else None


def _if_file(path: Path) -> Path | None:
    return path if path.is_file() else None


def locate_sequence(root: str | os.PathLike, number: int, site: Site = HARBOR) -> SequenceFiles:
    """Finds one sequence's files under ``root``.

    Works whether every tarball was extracted into its own folder or all into one; the ground
    truth prefers the ``new_`` file over the old one (whose scale is about 30 % off).
    """
    root = dataset_root(root, site)
    image_csv = _find_one(root, site.image_csv(number), required=True)
    raw = image_csv.parent
    image_dir = raw / site.images_folder(number)
    if not image_dir.is_dir():
        raise DataFormatError(f"{image_dir}: image folder listed by {image_csv.name} does not exist")
    imu_csv = raw / site.imu_csv(number)
    if not imu_csv.is_file():
        raise DataFormatError(f"{imu_csv}: required IMU file not found beside {image_csv.name}")
    groundtruth = _find_one(root, site.groundtruth_file(number, new=True), required=False)
    groundtruth = groundtruth or _find_one(root, site.groundtruth_file(number, new=False), required=False)
    if groundtruth is None:
        raise DataFormatError(
            f"{root}: no ground truth for sequence {number} "
            f"({site.groundtruth_file(number)} or {site.groundtruth_file(number, new=False)})"
        )
    return SequenceFiles(
        site=site,
        number=number,
        image_csv=image_csv,
        image_dir=image_dir,
        imu_csv=imu_csv,
        groundtruth=groundtruth,
        camera_yaml=_find_one(root, site.camera_yaml, required=True),
        imu_camera_yaml=_find_one(root, site.imu_camera_yaml, required=True),
        imu_noise_yaml=_find_one(root, site.imu_noise_yaml, required=False),
        mag_csv=_if_file(raw / site.mag_csv(number)),
        depth_csv=_if_file(raw / site.depth_csv(number)),
    )


def available_sequences(root: str | os.PathLike, site: Site = HARBOR) -> list[int]:
    """Sequence numbers whose image CSV exists under ``root`` (symlinked folders included)."""
    pattern = re.compile(rf"^{site.prefix}img_sequence_(\d+)\.csv$")
    numbers = set()
    for _, _, filenames in _walk(dataset_root(root, site), SEARCH_DEPTH):
        numbers.update(int(m.group(1)) for m in map(pattern.match, filenames) if m)
    return sorted(numbers)


# ----------------------------------------------------------------------------------------------
# Reading


def read_lines(path: Path) -> list[str]:
    """The file's lines; a byte-order mark is dropped, a last line without a line end refused (a file
    cut short can end in a number that still parses: ``e-01`` cut to ``e-0``)."""
    if not path.is_file():
        raise DataFormatError(f"{path}: file not found")
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as err:
        raise DataFormatError(f"{path}: cannot read as text ({err})") from err
    lines = text.splitlines()
    if text and not text.endswith(("\n", "\r")):
        raise DataFormatError(
            f"{path}:{len(lines)}: the last line has no line end, so the file may be cut short "
            f"({lines[-1][-40:]!r}); if it is complete, add a line end"
        )
    return lines


def _check_header(path: Path, lines: list[str], expected: str) -> None:
    """``expected``'s columns exactly, then any further columns (a recorder's extras, read past)."""
    found = lines[0].rstrip() if lines else "<empty file>"
    wanted = expected.split(",")
    if found.split(",")[: len(wanted)] != wanted:
        raise DataFormatError(f"{path}:1: header is {found!r}, expected exactly {expected!r} (further columns may follow)")


def parse_timestamp(path: Path, line_no: int, text: str) -> int:
    text = text.strip()
    try:
        return int(text)
    except ValueError:
        pass
    try:
        value = float(text)
    except ValueError:
        raise DataFormatError(f"{path}:{line_no}: timestamp {text!r} is not a number") from None
    if not math.isfinite(value) or value < 0:
        raise DataFormatError(f"{path}:{line_no}: timestamp {text!r} is not a finite non-negative number")
    return int(round(value))


def parse_floats(path: Path, line_no: int, fields: Iterable[str], what: str) -> list[float]:
    values = []
    for field in fields:
        try:
            value = float(field)
        except ValueError:
            raise DataFormatError(f"{path}:{line_no}: {what} value {field.strip()!r} is not a number") from None
        if not math.isfinite(value):
            raise DataFormatError(f"{path}:{line_no}: {what} value {field.strip()!r} is not finite")
        values.append(value)
    return values


def unique_frames(path: Path, timestamps: np.ndarray, names: list[str], line_nos: list[int] | np.ndarray) -> np.ndarray:
    """The rows of an image CSV to keep: a row repeated whole is dropped (with a warning).

    Raises:
        DataFormatError: a timestamp goes back, or two different frames share one (whose time it
            is cannot be told), naming the lines.
    """
    keep = increasing_rows(path, timestamps, line_nos)
    for dropped in np.setdiff1d(np.arange(len(names)), keep):
        kept = keep[np.searchsorted(keep, dropped) - 1]
        if names[dropped] != names[kept]:
            raise DataFormatError(f"{path}:{line_nos[dropped]}: frame {names[dropped]} has the timestamp {timestamps[dropped]} "
                                  f"of frame {names[kept]} (line {line_nos[kept]})")
    return keep


def read_image_csv(path: Path, image_dir: Path, check_files: bool = True) -> ImageIndex:
    """Reads and validates the image CSV; with ``check_files`` every listed PNG must exist."""
    lines = read_lines(path)
    _check_header(path, lines, IMAGE_CSV_HEADER)
    stamps, names, numbers, line_nos = [], [], [], []
    for line_no, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        fields = line.split(",")
        if len(fields) < 2:
            raise DataFormatError(f"{path}:{line_no}: expected 'timestamp,frame_id', got {line!r}")
        name = fields[1].strip()
        match = FRAME_NAME.match(name)
        if not match:
            raise DataFormatError(f"{path}:{line_no}: frame name {name!r} is not like frame000000.png")
        stamps.append(parse_timestamp(path, line_no, fields[0]))
        names.append(name)
        numbers.append(int(match.group(1)))
        line_nos.append(line_no)
    if len(stamps) < 2:
        raise DataFormatError(f"{path}: fewer than two frames listed")
    timestamps = np.array(stamps, dtype=np.int64)
    keep = unique_frames(path, timestamps, names, line_nos)
    names, line_nos = [names[k] for k in keep], [line_nos[k] for k in keep]
    if check_files:
        _check_frames_on_disk(path, image_dir, names, line_nos)
    return ImageIndex(path, image_dir, timestamps[keep], tuple(names), np.array(numbers, dtype=np.int64)[keep])


def _check_frames_on_disk(csv_path: Path, image_dir: Path, names: list[str], line_nos: list[int]) -> None:
    present = set(os.listdir(image_dir))
    for name, line_no in zip(names, line_nos):
        if name not in present:
            raise DataFormatError(f"{image_dir / name}: frame listed at {csv_path}:{line_no} is missing")
        with open(image_dir / name, "rb") as handle:
            if handle.read(len(PNG_SIGNATURE)) != PNG_SIGNATURE:
                raise DataFormatError(
                    f"{image_dir / name}: frame listed at {csv_path}:{line_no} is not a readable PNG"
                )


def read_imu_csv(path: Path, max_gap_samples: float = MAX_IMU_GAP_SAMPLES) -> ImuData:
    """Reads and validates an EuRoC-layout IMU CSV (exponent notation accepted)."""
    lines = read_lines(path)
    _check_header(path, lines, IMU_CSV_HEADER)
    stamps, values, line_nos = [], [], []
    for line_no, line in enumerate(lines[1:], start=2):
        if not line.strip():
            continue
        fields = line.split(",")
        if len(fields) < 7:
            raise DataFormatError(f"{path}:{line_no}: expected at least 7 columns, got {len(fields)}")
        stamps.append(parse_timestamp(path, line_no, fields[0]))
        values.append(parse_floats(path, line_no, fields[1:7], "IMU"))
        line_nos.append(line_no)
    if len(stamps) < 2:
        raise DataFormatError(f"{path}: fewer than two IMU samples")
    keep = increasing_rows(path, np.array(stamps, dtype=np.int64), line_nos)
    timestamps, rows = np.array(stamps, dtype=np.int64)[keep], np.array(line_nos)[keep]
    steps = np.diff(timestamps)
    nominal = float(np.median(steps))
    gaps = np.flatnonzero(steps > max_gap_samples * nominal)
    if gaps.size:
        k = gaps[0] + 1
        raise DataFormatError(
            f"{path}:{rows[k]}: IMU gap of {steps[k - 1] / 1e9:.4f} s before this sample "
            f"({steps[k - 1] / nominal:.1f} nominal periods; at most {max_gap_samples:g} allowed)"
        )
    array = np.array(values, dtype=np.float64)[keep]
    return ImuData(path, timestamps, array[:, :3], array[:, 3:])


def read_groundtruth(path: Path, last_frame: int | None = None) -> GroundTruth:
    """Reads ``img_number tx ty tz qx qy qz qw`` rows (``#`` lines skipped) and validates them."""
    frames, values, line_nos = [], [], []
    for line_no, line in enumerate(read_lines(path), start=1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        fields = line.split()
        if len(fields) != 8:
            raise DataFormatError(f"{path}:{line_no}: expected 8 columns 'img_number tx ty tz qx qy qz qw'")
        numbers = parse_floats(path, line_no, fields, "ground-truth")
        if abs(numbers[0] - round(numbers[0])) > 1e-6 or numbers[0] < 0:
            raise DataFormatError(f"{path}:{line_no}: img_number {fields[0]} is not a frame index")
        frame = int(round(numbers[0]))
        if last_frame is not None and frame > last_frame:
            raise DataFormatError(f"{path}:{line_no}: frame index {frame} is past the last frame {last_frame}")
        norm = float(np.linalg.norm(numbers[4:]))
        if not 0.5 < norm < 1.5:
            raise DataFormatError(f"{path}:{line_no}: quaternion norm {norm:.3f} is not close to 1")
        frames.append(frame)
        values.append(numbers[1:])
        line_nos.append(line_no)
    if len(frames) < 2:
        raise DataFormatError(f"{path}: fewer than two ground-truth poses")
    keep = increasing_rows(path, np.array(frames, dtype=np.int64), line_nos, what="frame index")
    array = np.array(values)[keep]
    quat = array[:, 3:] / np.linalg.norm(array[:, 3:], axis=1, keepdims=True)
    return GroundTruth(path, np.array(frames, dtype=np.int64)[keep], array[:, :3], quat)


def load_yaml(path: Path) -> dict:
    try:
        content = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as err:
        raise DataFormatError(f"{path}: cannot parse YAML ({err})") from err
    if not isinstance(content, dict):
        raise DataFormatError(f"{path}: expected a mapping at the top level")
    return content


def yaml_key(path: Path, content: dict, dotted: str):
    node = content
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            raise DataFormatError(f"{path}: missing key '{dotted}'")
        node = node[part]
    return node


def yaml_numbers(path: Path, value, dotted: str, shape: tuple[int, ...]) -> np.ndarray:
    try:
        array = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise DataFormatError(f"{path}: key '{dotted}' is not numeric") from None
    if array.shape != shape or not np.all(np.isfinite(array)):
        raise DataFormatError(f"{path}: key '{dotted}' must be {shape} finite numbers, got {value!r}")
    return array


def read_calibration(camera_yaml: Path, imu_camera_yaml: Path) -> Calibration:
    """Reads Kalibr's camera YAML and camera-IMU YAML (``cam0`` entries)."""
    cam = load_yaml(camera_yaml)
    model = str(yaml_key(camera_yaml, cam, "cam0.distortion_model"))
    if model != "equidistant":
        raise DataFormatError(f"{camera_yaml}: key 'cam0.distortion_model' is {model!r}; only 'equidistant' is supported")
    resolution = yaml_numbers(camera_yaml, yaml_key(camera_yaml, cam, "cam0.resolution"), "cam0.resolution", (2,))
    imu_cam = load_yaml(imu_camera_yaml)
    T_cam_imu = yaml_numbers(imu_camera_yaml, yaml_key(imu_camera_yaml, imu_cam, "cam0.T_cam_imu"), "cam0.T_cam_imu", (4, 4))
    rotation = T_cam_imu[:3, :3]
    if not np.allclose(rotation @ rotation.T, np.eye(3), atol=1e-3) or np.linalg.det(rotation) < 0:
        raise DataFormatError(f"{imu_camera_yaml}: key 'cam0.T_cam_imu' does not hold a rotation")
    shift = yaml_numbers(imu_camera_yaml, yaml_key(imu_camera_yaml, imu_cam, "cam0.timeshift_cam_imu"), "cam0.timeshift_cam_imu", ())
    return Calibration(
        resolution=(int(resolution[0]), int(resolution[1])),
        intrinsics=yaml_numbers(camera_yaml, yaml_key(camera_yaml, cam, "cam0.intrinsics"), "cam0.intrinsics", (4,)),
        distortion_model=model,
        distortion_coeffs=yaml_numbers(
            camera_yaml, yaml_key(camera_yaml, cam, "cam0.distortion_coeffs"), "cam0.distortion_coeffs", (4,)
        ),
        T_cam_imu=T_cam_imu,
        timeshift_cam_imu=float(shift),
    )


def read_imu_noise(path: Path) -> ImuNoise:
    """Reads a Kalibr IMU noise YAML."""
    content = load_yaml(path)
    fields = {name: float(yaml_numbers(path, yaml_key(path, content, name), name, ())) for name in ImuNoise.__dataclass_fields__}
    return ImuNoise(**fields)


def frame_track(groundtruth: GroundTruth, images: ImageIndex) -> PoseTrack:
    """AQUALOC's ground truth (poses at frame numbers) on the frames' camera stamps.

    Raises:
        DataFormatError: a ground-truth frame is not listed in the image CSV.
    """
    rows = np.clip(np.searchsorted(images.frame_numbers, groundtruth.frame_numbers), 0, len(images.frame_numbers) - 1)
    missing = np.flatnonzero(images.frame_numbers[rows] != groundtruth.frame_numbers)
    if missing.size:
        raise DataFormatError(f"{groundtruth.path}: frame {int(groundtruth.frame_numbers[missing[0]])} is not listed in {images.csv_path}")
    return PoseTrack(groundtruth.path, images.timestamps_ns[rows], poses_from_quaternions(groundtruth.positions, groundtruth.quat_xyzw))


@dataclass(frozen=True)
class AqualocSource:
    """The AQUALOC layout (the real download, or what ``duvio-synth`` writes) as a :class:`~duvio.data.records.Source`."""

    root: Path
    site: str = HARBOR.name

    @property
    def layout(self) -> Site:
        return get_site(self.site)

    def available(self) -> list[int]:
        return available_sequences(self.root, self.layout)

    def sequence_name(self, number: int) -> str:
        return self.layout.sequence_name(number)

    def read(self, number: int, check_files: bool = True) -> Recording:
        files = locate_sequence(self.root, number, self.layout)
        images = read_image_csv(files.image_csv, files.image_dir, check_files=check_files)
        imu = read_imu_csv(files.imu_csv)
        groundtruth = read_groundtruth(files.groundtruth, last_frame=int(images.frame_numbers[-1]))
        calibration = read_calibration(files.camera_yaml, files.imu_camera_yaml)
        return Recording(files.name, images, imu, frame_track(groundtruth, images), calibration)


# ----------------------------------------------------------------------------------------------
# Writing (used by the synthetic generator and the degraded-copy export)


def _csv(header: str, timestamps_ns: np.ndarray, columns: list[np.ndarray], fmt: str) -> str:
    rows = [header]
    data = np.column_stack(columns) if columns else np.zeros((len(timestamps_ns), 0))
    for stamp, values in zip(timestamps_ns, data):
        rows.append(",".join([str(int(stamp)), *(format(v, fmt) for v in values)]))
    return "\n".join(rows) + "\n"


def write_image_csv(path: Path, timestamps_ns: np.ndarray, filenames: Iterable[str]) -> None:
    lines = [IMAGE_CSV_HEADER, *(f"{int(t)},{name}" for t, name in zip(timestamps_ns, filenames))]
    write_text_atomic(path, "\n".join(lines) + "\n")


def write_imu_csv(path: Path, timestamps_ns: np.ndarray, gyro: np.ndarray, accel: np.ndarray) -> None:
    write_text_atomic(path, _csv(IMU_CSV_HEADER, timestamps_ns, [gyro, accel], ".10e"))


def write_mag_csv(path: Path, timestamps_ns: np.ndarray, field: np.ndarray) -> None:
    write_text_atomic(path, _csv(MAG_CSV_HEADER, timestamps_ns, [field], ".6e"))


def write_depth_csv(path: Path, timestamps_ns: np.ndarray, depth_m: np.ndarray) -> None:
    write_text_atomic(path, _csv(DEPTH_CSV_HEADER, timestamps_ns, [depth_m], ".6f"))


def write_groundtruth(path: Path, frame_numbers: np.ndarray, positions: np.ndarray, quat_xyzw: np.ndarray) -> None:
    lines = [GROUND_TRUTH_HEADER]
    for frame, p, q in zip(frame_numbers, positions, quat_xyzw):
        lines.append(" ".join([f"{float(frame):.1f}", *(f"{v:.9f}" for v in (*p, *q))]))
    write_text_atomic(path, "\n".join(lines) + "\n")


def calibration_files(site: Site, calib: Calibration, noise: ImuNoise) -> dict[str, str]:
    """The three Kalibr YAMLs of a site's calibration folder: file name -> text."""
    camera = {
        "camera_model": "pinhole",
        "distortion_model": calib.distortion_model,
        "distortion_coeffs": [float(v) for v in calib.distortion_coeffs],
        "intrinsics": [float(v) for v in calib.intrinsics],
        "resolution": list(calib.resolution),
        "rostopic": "/camera/image_raw",
    }
    imu_camera = {**camera, "T_cam_imu": calib.T_cam_imu.tolist(), "timeshift_cam_imu": calib.timeshift_cam_imu}
    noise_yaml = {**{k: float(v) for k, v in vars(noise).items()}, "rostopic": "/imu/data"}
    return {
        name: yaml.safe_dump(content, sort_keys=True)
        for name, content in (
            (site.camera_yaml, {"cam0": camera}),
            (site.imu_camera_yaml, {"cam0": imu_camera}),
            (site.imu_noise_yaml, noise_yaml),
        )
    }
