"""Shared fixtures: tiny synthetic AQUALOC-format datasets generated once per test session."""

from __future__ import annotations

import hashlib
import os
import pickle
import shutil
import subprocess
import sys
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch
from hypothesis import settings

import duvio
from duvio.data.aqualoc import (
    HARBOR,
    HARBOR_CALIBRATION,
    GroundTruth,
    ImageIndex,
    ImuData,
    frame_track,
)
from duvio.inertial import InertialState
from duvio.synth.generator import GeneratedSequence, generate_dataset

if os.environ.get("PYTEST_XDIST_WORKER"):  # `make test` runs the suite on one worker per core: one thread each
    _THREADS = str(max(1, (os.cpu_count() or 1) // int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))))
    os.environ["OMP_NUM_THREADS"] = _THREADS  # the commands the tests start inherit it
    torch.set_num_threads(int(_THREADS))

settings.register_profile("ci", derandomize=True, print_blob=True)
settings.register_profile("dev")
settings.load_profile("ci" if os.environ.get("CI") else "dev")
"""Hypothesis: the same examples on every CI run (``CI=true``), fresh ones locally."""


def pytest_collection_modifyitems(config, items) -> None:
    """Tests marked ``gpu`` skip cleanly on a machine without CUDA (CI has none)."""
    if torch.cuda.is_available():
        return
    skip = pytest.mark.skip(reason="needs a CUDA device")
    for item in items:
        if "gpu" in item.keywords:
            item.add_marker(skip)


TINY_FRAMES = 36
TINY_TEXELS = 512


def _generate(folder: Path, sequences: tuple[int, ...] = (1, 7), **kwargs) -> tuple[Path, dict[int, GeneratedSequence]]:
    generated = generate_dataset(
        folder, list(sequences), seed=0, num_frames=TINY_FRAMES, seabed_texels=TINY_TEXELS, progress=False, **kwargs
    )
    return folder / HARBOR.folder, {g.number: g for g in generated}


def _package_digest() -> str:
    """SHA-1 of the package's sources: a generated dataset is reused only by the code that made it."""
    digest = hashlib.sha1()
    for path in sorted(Path(duvio.__file__).parent.rglob("*.py")):
        digest.update(path.read_bytes())
    return digest.hexdigest()


def _shared_dataset(request, tmp_path_factory, name: str, sequences: tuple[int, ...] = (1, 7), **kwargs):
    """A tiny dataset generated once and kept in pytest's cache folder, so that test processes (and
    mutation-testing runs) that follow reuse it; without the cache plugin, generated for this session."""
    if getattr(request.config, "cache", None) is None:
        return _generate(tmp_path_factory.mktemp(name), sequences, **kwargs)
    key = hashlib.sha1(repr((name, sequences, sorted(kwargs.items()), TINY_FRAMES, TINY_TEXELS, _package_digest())).encode())
    folder = request.config.cache.mkdir("duvio-datasets") / f"{name}-{key.hexdigest()[:16]}"
    if not (folder / "generated.pkl").is_file():
        scratch = Path(tempfile.mkdtemp(dir=folder.parent, prefix=f".{name}-"))
        _, generated = _generate(scratch, sequences, **kwargs)
        (scratch / "generated.pkl").write_bytes(pickle.dumps(generated))
        try:
            scratch.rename(folder)
        except OSError:  # another process kept its copy first
            shutil.rmtree(scratch)
    return folder / HARBOR.folder, pickle.loads((folder / "generated.pkl").read_bytes())


@pytest.fixture(scope="session")
def tiny_dataset(request, tmp_path_factory) -> tuple[Path, dict[int, GeneratedSequence]]:
    """Sequences h01 and h07 with IMU noise (read-only: copy before changing files)."""
    return _shared_dataset(request, tmp_path_factory, "tiny")


@pytest.fixture(scope="session")
def noise_free_dataset(request, tmp_path_factory) -> tuple[Path, dict[int, GeneratedSequence]]:
    """Sequences h01 and h07 with an exact, bias-free IMU (read-only)."""
    return _shared_dataset(request, tmp_path_factory, "noise_free", imu_noise=False)


@pytest.fixture(scope="session")
def random_motion_dataset(request, tmp_path_factory) -> tuple[Path, dict[int, GeneratedSequence]]:
    """Randomised-motion sequences 8 (lateral), 9 (backwards), 10 (hovering), 11 (mixed), exact IMU (read-only)."""
    return _shared_dataset(request, tmp_path_factory, "random_motion", (8, 9, 10, 11), imu_noise=False)


@pytest.fixture
def dataset_copy(tiny_dataset, tmp_path) -> Path:
    """A private copy of the tiny dataset's site folder, free to damage."""
    root, _ = tiny_dataset
    return Path(shutil.copytree(root, tmp_path / HARBOR.folder))


def small_dehazer_file(path: Path, image_size: list[int], brighten: bool = False) -> Path:
    """A small generator dehazer file trained at ``image_size``; ``brighten``: its head moved off the identity."""
    from duvio.models.dehazer import build_dehazer, save_dehazer

    spec = {"name": "generator", "backbone": "mobilenet_v2", "decoder_channels": [16, 8, 8, 8, 8], "output": "affine",
            "frames": {"image_size": list(image_size), "cache_size": None}}
    generator = build_dehazer(spec)
    if brighten:
        with torch.no_grad():
            generator.head.bias.copy_(torch.tensor([0.2, 0.05]))
    save_dehazer(path, spec, generator)
    return path


BIN = Path(sys.executable).parent
RELEASE = Path(__file__).resolve().parents[1] / "experiments" / "motion_from_images" / "uvio_motion.ckpt"
"""The released U-VIO weights, which `make demo` evaluates."""
"""Where the console scripts of this environment are."""


def run_cli(*args: str, cwd: Path, ok: bool = True, timeout: int = 600) -> subprocess.CompletedProcess:
    """Runs a duvio console command as a user would; with ``ok`` it must exit 0 (its output shown if not)."""
    result = subprocess.run([str(BIN / args[0]), *args[1:]], cwd=cwd, capture_output=True, text=True, timeout=timeout)
    if ok:
        assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-4000:]
    return result


def tiny_overrides(root: Path, cache: Path) -> list[str]:
    """duvio-train overrides for the tiny dataset: h01 trains, h07 validates and tests, 64 x 32 frames, five-frame windows."""
    return [
        f"data.root={root}", f"data.cache_dir={cache}", "data.train_sequences=[1]", "data.val_sequences=[7]",
        "data.test_sequences=[7]", "data.image_size=[64,32]", "data.cache_size=[64,32]", "data.seq_len=5",
        "data.num_workers=0", "data.batch_size=4", "trainer.enable_progress_bar=false",
    ]


T_CI = HARBOR_CALIBRATION.T_cam_imu


def imu_state(trajectory, t: float) -> InertialState:
    """The true IMU state (rotation, velocity, position in the world) of a generated trajectory at ``t``."""
    kin = trajectory.kinematics(np.array([t]))
    r_ci, t_ci = T_CI[:3, :3], T_CI[:3, 3]
    return InertialState(
        rotation=kin.rotation[0] @ r_ci,
        velocity=kin.velocity[0] + kin.rotation_dot[0] @ t_ci,
        position=kin.position[0] + kin.rotation[0] @ t_ci,
    )


FRAME_NS = 50_000_000  # 20 Hz
IMU_NS = 5_000_000  # 200 Hz
T0_NS = 1_500_000_000_000_000_000


def hand_made_inputs(frames: int = 20, gt: range = range(0, 20, 5), imu_from: int = 0, imu_to: int | None = None, shift_s: float = 0.0):
    """Inputs of :func:`duvio.data.sync.synchronize`, made by hand.

    Frames 0..N-1 at 20 Hz; ground truth at the frames ``gt``, moving 1 m/s along x; IMU at 200 Hz
    from frame ``imu_from`` to frame ``imu_to`` (camera clock) with a gyro that rises linearly in time,
    so that its resampling has an exact answer.
    """
    stamps = T0_NS + np.arange(frames, dtype=np.int64) * FRAME_NS
    images = ImageIndex(Path("cam0.csv"), Path("images"), stamps, tuple(f"frame{i:06d}.png" for i in range(frames)), np.arange(frames))
    shift_ns = round(shift_s * 1e9)
    end = frames - 1 if imu_to is None else imu_to
    imu_ns = np.arange(stamps[imu_from] + shift_ns, stamps[end] + shift_ns + 1, IMU_NS, dtype=np.int64)
    seconds = (imu_ns - T0_NS) / 1e9
    gyro = np.column_stack([seconds, -2 * seconds, np.full_like(seconds, 0.1)])
    imu = ImuData(Path("imu.csv"), imu_ns, gyro, np.tile([0.0, 0.0, 9.81], (len(imu_ns), 1)))
    numbers = np.array(list(gt))
    positions = np.column_stack([numbers * FRAME_NS / 1e9, np.zeros((len(numbers), 2))])
    truth = GroundTruth(Path("gt.txt"), numbers, positions, np.tile([0.0, 0.0, 0.0, 1.0], (len(numbers), 1)))
    calibration = replace(HARBOR_CALIBRATION, timeshift_cam_imu=shift_s)
    return images, imu, frame_track(truth, images), calibration


@pytest.fixture
def small_disk(tmp_path):
    """``mount(size)``: a tmpfs of ``size`` bytes (a full disk on demand), unmounted after the test;
    skipped where mounting is not allowed (the tests run as root in CI)."""
    mounted = []

    def mount(size: int, name: str = "disk", read_only: bool = False) -> Path:
        point = tmp_path / name
        point.mkdir(exist_ok=True)
        options = f"size={size}" + (",ro" if read_only else "")
        result = subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(point)], capture_output=True, text=True)
        if result.returncode != 0:
            pytest.skip(f"cannot mount a tmpfs here ({result.stderr.strip() or result.returncode})")
        mounted.append(point)
        return point

    yield mount
    for point in reversed(mounted):
        subprocess.run(["umount", "-l", str(point)], capture_output=True)


def read_sensor_csv(path: Path, columns: int) -> tuple[np.ndarray, np.ndarray]:
    """An optional sensor CSV the generator writes (magnetometer, depth, IMU biases): int64 ns stamps, values."""
    rows = [line.split(",") for line in path.read_text().splitlines() if line.strip() and not line.startswith("#")]
    assert rows and all(len(row) == columns + 1 for row in rows), path
    return np.array([int(row[0]) for row in rows], dtype=np.int64), np.array([[float(v) for v in row[1:]] for row in rows])


def hparams_tab(tensorboard_dir: Path) -> tuple[dict, set[str]]:
    """What TensorBoard's HParams tab shows for a run: ({setting: value}, the metric columns' tags)."""
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator
    from tensorboard.plugins.hparams.plugin_data_pb2 import HParamsPluginData

    events = EventAccumulator(str(tensorboard_dir))
    events.Reload()
    content = {tag: HParamsPluginData.FromString(data) for tag, data in events.PluginTagToContent("hparams").items()}
    settings = {
        name: value.WhichOneof("kind") and getattr(value, value.WhichOneof("kind"))
        for name, value in content["_hparams_/session_start_info"].session_start_info.hparams.items()
    }
    return settings, {m.name.tag for m in content["_hparams_/experiment"].experiment.metric_infos}
