"""Typed configuration schemas, registered in Hydra's ConfigStore so that a wrong key fails fast.

Relative paths in configs are resolved against the directory the command was started from.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from hydra.core.config_store import ConfigStore
from hydra.utils import to_absolute_path
from omegaconf import MISSING

CONF_DIR = str(Path(__file__).resolve().parents[1] / "conf")
"""The repository's ``conf/`` folder (the package is installed in editable mode)."""
ALL_SEQUENCES = [1, 2, 3, 4, 5, 6, 7]


@dataclass
class SynthConfig:
    """``duvio-synth``: write a synthetic harbor dataset in the AQUALOC layout.

    Attributes:
        out_dir: parent folder of ``Harbor_sites_sequences``.
        sequences: sequence numbers to write (1-7, increasing difficulty).
        num_frames: frames per sequence; ``None`` takes each preset's own count.
        seed: fixes everything; the same seed gives the same bytes.
        trajectory: optional TUM file (camera-to-world, world z up, seabed z = 0) driving the camera.
        imu_noise: white noise and random-walk biases on the IMU.
        gt_gaps: leave the presets' gaps in the ground truth.
        seabed_texels: side of the periodic seabed tile, 4 mm texels.
        workers: rendering threads.
        progress: show progress bars.
        reuse: keep sequences already written with the same settings instead of rewriting them.
    """

    out_dir: str = "${oc.env:DUVIO_DATA_DIR,data}/synthetic"
    sequences: list[int] = field(default_factory=lambda: list(ALL_SEQUENCES))
    num_frames: int | None = None
    seed: int = 0
    trajectory: str | None = None
    imu_noise: bool = True
    gt_gaps: bool = True
    seabed_texels: int = 4096
    workers: int = 2
    progress: bool = True
    reuse: bool = True


@dataclass
class DataConfig:
    """The dataset every training and evaluation command reads.

    Attributes:
        root: the ``Harbor_sites_sequences`` folder or its parent.
        site: ``harbor`` (or ``archaeo``).
        train_sequences: sequence numbers for training (paper: h02, h04, h06).
        val_sequences: for validation (paper: h03, h05).
        test_sequences: for testing (paper: h01, h07).
        fraction: leading fraction of each sequence used (paper: one third).
        cache_dir: where decoded frames are cached.
        synthesize_if_missing: generate the default synthetic dataset when ``root`` has none.
        seed: seed of that generation.
        seq_len: frames per training window (paper: 11).
        stride: frames between the starts of training windows.
        image_size: (W, H) the network sees, resized on the device (paper: 512 x 256).
        cache_size: (W, H) of the frame cache; ``None`` caches the native frames.
        batch_size: windows (pose) or frames (dehazer) per batch.
        num_workers: DataLoader worker processes.
    """

    root: str = MISSING
    site: str = "harbor"
    train_sequences: list[int] = field(default_factory=lambda: [2, 4, 6])
    val_sequences: list[int] = field(default_factory=lambda: [3, 5])
    test_sequences: list[int] = field(default_factory=lambda: [1, 7])
    fraction: float = 1.0
    cache_dir: str = "${oc.env:DUVIO_CACHE_DIR,data/cache}"
    synthesize_if_missing: bool = True
    seed: int = 0
    seq_len: int = 11
    stride: int = 1
    image_size: list[int] = field(default_factory=lambda: [512, 256])
    cache_size: list[int] | None = None
    batch_size: int = 16
    num_workers: int = 2


@dataclass
class ScenarioConfig:
    """Which disturbance each split sees (names of :func:`duvio.scenarios.build_scenario`).

    Attributes:
        train: scenario of the training batches.
        val: scenario of the validation batches.
        test: scenario of the test batches.
        severity: in [0, 1] for all of them; ``None`` takes each scenario's paper default.
        seed: seeds the validation and test degradations, so that every evaluation sees the same frames.
    """

    train: str = "original"
    val: str = "original"
    test: str = "original"
    severity: float | None = None
    seed: int = 0


def absolute(path: str) -> Path:
    """A config path resolved against the launch directory (Hydra may have changed the cwd)."""
    return Path(to_absolute_path(str(Path(path).expanduser())))


def register_configs() -> None:
    """Stores every schema under the name its YAML files extend."""
    store = ConfigStore.instance()
    store.store(name="synth_schema", node=SynthConfig)
    store.store(group="data", name="schema", node=DataConfig)
    store.store(group="scenario", name="schema", node=ScenarioConfig)


register_configs()
