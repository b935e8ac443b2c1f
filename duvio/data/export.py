"""A degraded copy of a sequence in the AQUALOC layout, for running other VIO/SLAM tools on it."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import cv2
import numpy as np
import torch
from tqdm import tqdm

from duvio.data import aqualoc
from duvio.data.cache import decode_frame
from duvio.data.transforms import degradation_seed, seeded
from duvio.errors import write_bytes_atomic
from duvio.scenarios import build_scenario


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
) -> Path:
    """Writes ``out_dir/<site folder>/...``: the sequence's files, with every frame degraded.

    Frames are degraded at their native resolution in consecutive chunks of ``window`` frames; a
    chunk shares one medium and warp (as a training window does), noise and snow change per frame.
    Chunk ``k`` is seeded from ``(seed, sequence, first frame)``, so the same call writes the same bytes.

    Returns:
        The site folder of the copy.
    """
    module = build_scenario(scenario, severity)  # an unknown name fails before anything is written
    layout = aqualoc.get_site(site)
    source = aqualoc.dataset_root(root, layout)
    files = aqualoc.locate_sequence(source, number, layout)
    images = aqualoc.read_image_csv(files.image_csv, files.image_dir)
    target = Path(out_dir) / layout.folder
    if target.resolve().is_relative_to(source.resolve()) or source.resolve().is_relative_to(target.resolve()):
        raise ValueError(f"{target}: the copy must not overwrite the source dataset, nor lie inside it ({source})")
    extras = [files.imu_noise_yaml, files.mag_csv, files.depth_csv]
    old_gt = files.groundtruth.with_name(layout.groundtruth_file(number, new=False))
    for path in [files.imu_csv, files.groundtruth, files.camera_yaml, files.imu_camera_yaml, old_gt, *extras]:
        if path is not None and path.is_file():
            destination = target / path.relative_to(source)
            destination.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(path, destination)
    image_dir = target / files.image_dir.relative_to(source)
    image_dir.mkdir(parents=True, exist_ok=True)
    paths = images.paths()
    starts = range(0, len(paths), window)
    for start in tqdm(starts, desc=f"degrade {files.name} ({scenario})", disable=not progress):
        chunk = np.stack([decode_frame(p, None) for p in paths[start : start + window]])
        frames = torch.from_numpy(chunk).float().div(255.0)[None, :, None]
        degraded = seeded(module, frames, degradation_seed(seed, scenario, files.name, start))
        pixels = (degraded[0, :, 0] * 255.0).round().to(torch.uint8).numpy()
        for offset, image in enumerate(pixels):
            _, png = cv2.imencode(".png", image, [cv2.IMWRITE_PNG_COMPRESSION, 3])
            write_bytes_atomic(image_dir / paths[start + offset].name, png.tobytes())
    aqualoc.write_image_csv(target / files.image_csv.relative_to(source), images.timestamps_ns, images.filenames)
    return target
