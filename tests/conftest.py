"""Shared fixtures: tiny synthetic AQUALOC-format datasets generated once per test session."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from duvio.data.aqualoc import HARBOR
from duvio.synth.generator import GeneratedSequence, generate_dataset

TINY_FRAMES = 36
TINY_TEXELS = 512


def _generate(folder: Path, **kwargs) -> tuple[Path, dict[int, GeneratedSequence]]:
    generated = generate_dataset(
        folder, [1, 7], seed=0, num_frames=TINY_FRAMES, seabed_texels=TINY_TEXELS, progress=False, **kwargs
    )
    return folder / HARBOR.folder, {g.number: g for g in generated}


@pytest.fixture(scope="session")
def tiny_dataset(tmp_path_factory) -> tuple[Path, dict[int, GeneratedSequence]]:
    """Sequences h01 and h07 with IMU noise (read-only: copy before changing files)."""
    return _generate(tmp_path_factory.mktemp("tiny"))


@pytest.fixture(scope="session")
def noise_free_dataset(tmp_path_factory) -> tuple[Path, dict[int, GeneratedSequence]]:
    """Sequences h01 and h07 with an exact, bias-free IMU."""
    return _generate(tmp_path_factory.mktemp("noise_free"), imu_noise=False)


@pytest.fixture
def dataset_copy(tiny_dataset, tmp_path) -> Path:
    """A private copy of the tiny dataset's site folder, free to damage."""
    root, _ = tiny_dataset
    return Path(shutil.copytree(root, tmp_path / HARBOR.folder))
