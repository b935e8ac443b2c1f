"""Frame cache: PNGs decoded and resized once per (sequence, resolution) into a uint8 memmap.

A cache file is a ``.npy`` array of shape (N, H, W) holding every frame of an image CSV, in CSV
order. Its name carries a fingerprint of the source (folder, file names, sizes and mtimes, and the
resolution), so a changed source builds a new cache and the stale one is removed. The array is
written under a temporary name and renamed when complete: an interrupted build never loads. Its
space is checked and reserved on disk before any frame is written, so a full disk is an ``OSError``
naming the file (a memory map written over a full disk would kill the process with SIGBUS).
Loaded caches are read-only memmaps, shared by worker processes through the page cache.
"""

from __future__ import annotations

import hashlib
import logging
import os
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from duvio.data.records import ImageIndex
from duvio.errors import (
    DataFormatError,
    atomic_path,
    remove_dead_temporaries,
    require_space,
    reserve,
)

log = logging.getLogger(__name__)


def _fingerprint(images: ImageIndex, size: tuple[int, int] | None) -> str:
    digest = hashlib.sha1(f"{images.image_dir.resolve()}|{size}".encode())
    for name in images.filenames:
        stat = (images.image_dir / name).stat()
        digest.update(f"|{name}:{stat.st_size}:{stat.st_mtime_ns}".encode())
    return digest.hexdigest()[:16]


def resize_frame(image: np.ndarray, size: tuple[int, int] | None) -> np.ndarray:
    """(H, W) uint8 frame at ``size`` = (W, H) with area interpolation (as cached); ``None`` keeps it."""
    if size is not None and (image.shape[1], image.shape[0]) != tuple(size):
        return cv2.resize(image, tuple(size), interpolation=cv2.INTER_AREA)
    return image


def decode_frame(path: Path, size: tuple[int, int] | None) -> np.ndarray:
    """Reads one 8-bit grayscale PNG, resized to ``size`` = (W, H) with area interpolation."""
    image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
    if image is None:
        raise DataFormatError(f"{path}: cannot decode image")
    return resize_frame(image, size)


def _complete(path: Path, frames: int) -> bool:
    """Whether a cache file has a valid header for ``frames`` frames and all of their bytes."""
    try:
        with open(path, "rb") as handle:
            version = np.lib.format.read_magic(handle)
            reader = np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
            shape, _, dtype = reader(handle)
            offset = handle.tell()
    except (ValueError, OSError, SyntaxError):
        return False
    return len(shape) == 3 and shape[0] == frames and dtype == np.uint8 and path.stat().st_size == offset + int(np.prod(shape))


class FrameCache:
    """Decoded frames on disk, keyed by source and resolution.

    Args:
        directory: where cache files live (created on demand).
        workers: decoding threads (OpenCV releases the GIL).
    """

    def __init__(self, directory: str | os.PathLike, workers: int | None = None) -> None:
        self.directory = Path(directory).expanduser()
        self.workers = workers or os.cpu_count() or 1

    def path_for(self, images: ImageIndex, size: tuple[int, int] | None) -> Path:
        """The cache file that holds ``images`` at ``size`` = (W, H) (``None``: native size)."""
        label = "native" if size is None else f"{size[0]}x{size[1]}"
        folder = hashlib.sha1(str(images.image_dir.resolve()).encode()).hexdigest()[:8]
        return self.directory / f"{images.image_dir.name}-{folder}-{label}-{_fingerprint(images, size)}.npy"

    def ensure(
        self, images: ImageIndex, size: tuple[int, int] | None = None, progress: bool = True, native: tuple[int, int] | None = None
    ) -> Path:
        """The cache file of ``images`` at ``size``, built first if it is missing, stale or truncated.

        Args:
            native: (W, H) every frame must have on disk (the calibration's resolution); ``None``: any size,
                every frame resized to ``size``.
        """
        path = self.path_for(images, size)
        if path.is_file() and not _complete(path, len(images.filenames)):
            log.warning(f"{path}: truncated or damaged frame cache, rebuilding it")
            path.unlink()
        if not path.is_file():
            self._build(images, size, path, progress, native)
        return path

    def load(self, images: ImageIndex, size: tuple[int, int] | None = None, progress: bool = True) -> np.ndarray:
        """(N, H, W) uint8 read-only memmap of every frame in ``images``; built on first use."""
        return np.load(self.ensure(images, size, progress), mmap_mode="r")

    def _build(self, images: ImageIndex, size: tuple[int, int] | None, path: Path, progress: bool, native: tuple[int, int] | None) -> None:
        paths = images.paths()
        first = decode_frame(paths[0], None)
        shape = (len(paths), *resize_frame(first, size).shape)
        header = 128  # numpy's .npy header for a 3-d uint8 array
        require_space(self.directory, header + int(np.prod(shape)), f"the frame cache of {images.image_dir}")
        with atomic_path(path) as tmp:
            array = np.lib.format.open_memmap(tmp, mode="w+", dtype=np.uint8, shape=shape)
            reserve(tmp, tmp.stat().st_size)

            def fill(index: int) -> None:
                frame = decode_frame(paths[index], None)
                if native is not None and (frame.shape[1], frame.shape[0]) != tuple(native):
                    raise DataFormatError(
                        f"{paths[index]}: {frame.shape[1]} x {frame.shape[0]} pixels, but the calibration is for "
                        f"{native[0]} x {native[1]} (set data.check_frame_size=false to resize such frames deliberately)"
                    )
                frame = resize_frame(frame, size)
                if frame.shape != shape[1:]:  # no size given: every frame must match the first
                    raise DataFormatError(f"{paths[index]}: size {frame.shape} differs from {shape[1:]}")
                array[index] = frame

            with ThreadPoolExecutor(self.workers) as pool:
                jobs = pool.map(fill, range(len(paths)))
                for _ in tqdm(jobs, total=len(paths), desc=f"cache {images.image_dir.name}", disable=not progress):
                    pass
            array.flush()
        prefix = path.name.rsplit("-", 1)[0]
        for stale in self.directory.glob(f"{prefix}-*.npy"):
            if stale != path:
                stale.unlink(missing_ok=True)
        remove_dead_temporaries(self.directory, f"{prefix}-*.npy")
