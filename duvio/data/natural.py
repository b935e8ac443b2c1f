"""Natural photographs for the dehazer: scenes and textures beyond the generator's seabed.

The photographs are the samples that scikit-image ships inside its wheel (no download), read as
grayscale. Two disjoint sets: :data:`NATURAL_TRAIN` teaches the dehazer other worlds than the
generator's; :data:`NATURAL_TEST` is held out from every training and makes the natural-image test
of ``duvio-eval-dehazer images=natural``.

Each item is a crop at the frames' size, at a random scale and place, and with it, for frame pairs,
the same crop a few pixels further (a camera that moved): the pair is aligned up to that shift, as
the synthetic pairs are, so the dehazer's temporal term applies unchanged.
"""

from __future__ import annotations

from functools import cache

import cv2
import numpy as np
import torch
from skimage import data as skimage_data
from torch.utils.data import Dataset

NATURAL_TRAIN = ("astronaut", "brick", "coffee", "coins", "grass", "hubble_deep_field", "immunohistochemistry", "moon", "rocket")
"""scikit-image samples the dehazer may train on: photographs and two textures."""

NATURAL_TEST = ("camera", "chelsea", "gravel", "motorcycle")
"""Held-out samples: a street portrait, a cat, a gravel texture (seabed-like), a street scene."""

NATIVE_FRAME_SIZE = (640, 512)
"""(W, H) of natural frames when the data has no ``cache_size``: the harbor camera's frames."""

MAX_SHIFT_PX = 6.0
"""Largest shift between the two crops of a pair, in output pixels at the native frame size."""


@cache
def natural_photograph(name: str) -> np.ndarray:
    """One scikit-image sample as (H, W) uint8 grayscale (``motorcycle``: the stereo pair's left view)."""
    image = skimage_data.stereo_motorcycle()[0] if name == "motorcycle" else getattr(skimage_data, name)()
    if image.ndim == 3:
        image = cv2.cvtColor(image[..., :3], cv2.COLOR_RGB2GRAY)
    return np.ascontiguousarray(image, dtype=np.uint8)


def crop_pair(image: np.ndarray, size: tuple[int, int], rng: np.random.Generator, max_shift: float) -> tuple[np.ndarray, np.ndarray]:
    """A random crop of ``image`` resized to ``size`` (W, H), and the same crop moved by up to
    ``max_shift`` output pixels along each axis (subpixel, bilinear).

    The crop covers 50-90 % of the largest window of the frame's aspect that fits the image, so a
    frame shows the scene at several scales; half the crops are mirrored.
    """
    width, height = size
    fit = min(image.shape[1] / width, image.shape[0] / height)  # source pixels per output pixel, whole fit
    scale = fit * rng.uniform(0.5, 0.9)
    shift = rng.uniform(-max_shift, max_shift, 2)
    margin = np.abs(shift) * scale
    x0 = rng.uniform(margin[0], image.shape[1] - width * scale - margin[0])
    y0 = rng.uniform(margin[1], image.shape[0] - height * scale - margin[1])
    source = cv2.GaussianBlur(image, (0, 0), 0.5 * scale) if scale > 1.5 else image  # against aliasing

    def crop(dx: float, dy: float) -> np.ndarray:
        to_source = np.array([[scale, 0.0, x0 + dx * scale], [0.0, scale, y0 + dy * scale]])
        return cv2.warpAffine(source, to_source, (width, height), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                              borderMode=cv2.BORDER_REFLECT)

    first, second = crop(0.0, 0.0), crop(*shift)
    if rng.random() < 0.5:
        first, second = first[:, ::-1], second[:, ::-1]
    return np.ascontiguousarray(first), np.ascontiguousarray(second)


class NaturalFrames(Dataset):
    """Crops of natural photographs, served like :class:`duvio.data.windows.Frames`.

    Items: ``frame`` (1, H, W) uint8, ``index`` (``first_index`` + item), ``sequence`` (index into
    ``names``, the photograph), ``row`` (the item); with ``next_frame``, also ``next_frame``, the
    shifted crop. Item ``i`` is a function of ``(seed, i)`` alone.

    Args:
        names: photographs (of :data:`NATURAL_TRAIN` or :data:`NATURAL_TEST`), taken in turn.
        size: (W, H) of the frames.
        count: number of items.
        seed: fixes the crops.
        next_frame: also serve the shifted crop.
        first_index: ``index`` of the first item (after the synthetic frames it joins).
    """

    def __init__(
        self, names: tuple[str, ...], size: tuple[int, int], count: int, seed: int = 0, next_frame: bool = False,
        first_index: int = 0,
    ) -> None:
        unknown = sorted(set(names) - set(NATURAL_TRAIN) - set(NATURAL_TEST))
        if unknown:
            raise ValueError(f"unknown natural photographs {unknown}: known {[*NATURAL_TRAIN, *NATURAL_TEST]}")
        self.names = list(names)
        self.size = (int(size[0]), int(size[1]))
        self.count = int(count)
        self.seed = seed
        self.next_frame = next_frame
        self.first_index = first_index
        self.max_shift = MAX_SHIFT_PX * self.size[0] / NATIVE_FRAME_SIZE[0]

    def __len__(self) -> int:
        return self.count

    def __getitem__(self, item: int) -> dict:
        photo = item % len(self.names)
        rng = np.random.default_rng([self.seed, item])
        first, second = crop_pair(natural_photograph(self.names[photo]), self.size, rng, self.max_shift)
        sample = {"frame": torch.from_numpy(first)[None], "index": self.first_index + item, "sequence": photo, "row": item}
        if self.next_frame:
            sample["next_frame"] = torch.from_numpy(second)[None]
        return sample
