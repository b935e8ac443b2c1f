"""A degraded copy of a sequence for other VIO/SLAM tools: the AQUALOC layout, EuRoC ASL, or a ROS 1 bag."""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np
import torch
from torch import nn
from tqdm import tqdm

from duvio.data import aqualoc, euroc, rosbag
from duvio.data.aqualoc import ImageIndex, SequenceFiles
from duvio.data.cache import decode_frame
from duvio.data.transforms import degradation_seed, seeded
from duvio.errors import write_bytes_atomic
from duvio.scenarios import build_scenario, draws_name

FORMATS = ("aqualoc", "euroc", "rosbag")


def degraded_pngs(
    images: ImageIndex, module: nn.Module, scenario: str, seed: int, window: int, name: str, progress: bool = True
) -> Iterator[tuple[int, bytes]]:
    """``(row, PNG bytes)`` of every frame of ``images``, degraded by ``module`` (the scenario named
    ``scenario``, :func:`duvio.scenarios.build_scenario`) at its native resolution.

    Frames go in consecutive chunks of ``window``; a chunk shares one medium and warp (as a training
    window does), noise and snow change per frame. Chunk ``k`` is seeded from ``(seed, sequence,
    first frame)``, so the same call gives the same bytes.
    """
    paths = images.paths()
    for start in tqdm(range(0, len(paths), window), desc=f"degrade {name} ({scenario})", disable=not progress):
        chunk = np.stack([decode_frame(p, None) for p in paths[start : start + window]])
        frames = torch.from_numpy(chunk).float().div(255.0)[None, :, None]
        degraded = seeded(module, frames, degradation_seed(seed, draws_name(module, scenario), name, start))
        pixels = (degraded[0, :, 0] * 255.0).round().to(torch.uint8).numpy()
        for offset, image in enumerate(pixels):
            _, png = cv2.imencode(".png", image, [cv2.IMWRITE_PNG_COMPRESSION, 3])
            yield start + offset, png.tobytes()


def _write_aqualoc(target: Path, source: Path, files: SequenceFiles, images: ImageIndex, pngs: Iterator[tuple[int, bytes]]) -> None:
    """The sequence's own files under ``target`` (the copy's site folder), its frames replaced."""
    extras = [files.imu_noise_yaml, files.mag_csv, files.depth_csv]
    old_gt = files.groundtruth.with_name(files.site.groundtruth_file(files.number, new=False))
    for path in [files.imu_csv, files.groundtruth, files.camera_yaml, files.imu_camera_yaml, old_gt, *extras]:
        if path is not None and path.is_file():
            destination = target / path.relative_to(source)
            destination.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(path, destination)
    image_dir = target / files.image_dir.relative_to(source)
    image_dir.mkdir(parents=True, exist_ok=True)
    for row, png in pngs:
        write_bytes_atomic(image_dir / images.filenames[row], png)
    aqualoc.write_image_csv(target / files.image_csv.relative_to(source), images.timestamps_ns, images.filenames)


def export_degraded(
    root: str | os.PathLike,
    number: int,
    out_dir: str | os.PathLike,
    scenario: str,
    severity: float | None = None,
    seed: int = 0,
    window: int = 11,
    site: str = "harbor",
    progress: bool = True,
    fmt: str = "aqualoc",
) -> Path:
    """Writes a copy of one sequence with every frame degraded (:func:`degraded_pngs`).

    Args:
        fmt: ``aqualoc`` (``out_dir/<site folder>/...``, the sequence's files as they are),
            ``euroc`` (``out_dir/mav0/...``, :mod:`duvio.data.euroc`) or ``rosbag``
            (``out_dir/<sequence>_<scenario>.bag``, :mod:`duvio.data.rosbag`).

    Returns:
        What was written: the site folder, the folder holding ``mav0``, or the bag.
    """
    module = build_scenario(scenario, severity)  # an unknown name fails before anything is written
    if fmt not in FORMATS:
        raise ValueError(f"unknown export format {fmt!r}; known: {FORMATS}")
    layout = aqualoc.get_site(site)
    source = aqualoc.dataset_root(root, layout)
    files = aqualoc.locate_sequence(source, number, layout)
    images = aqualoc.read_image_csv(files.image_csv, files.image_dir)
    out = Path(out_dir)
    target = {"aqualoc": out / layout.folder, "euroc": out, "rosbag": out / f"{files.name}_{scenario}.bag"}[fmt]
    if target.resolve().is_relative_to(source.resolve()) or source.resolve().is_relative_to(target.resolve()):
        raise ValueError(f"{target}: the copy must not overwrite the source dataset, nor lie inside it ({source})")
    pngs = degraded_pngs(images, module, scenario, seed, window, files.name, progress)
    if fmt == "aqualoc":
        _write_aqualoc(target, source, files, images, pngs)
    elif fmt == "euroc":
        euroc.write_euroc(target, files, images, pngs)
    else:
        rosbag.write_bag(target, files, images, pngs)
    return target
