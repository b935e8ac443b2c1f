"""The frame cache: equal to decoding, reused, rebuilt on change, never loaded half-written."""

import os

import numpy as np
import pytest

from duvio.data import cache as cache_module
from duvio.data.aqualoc import HARBOR, locate_sequence, read_image_csv
from duvio.data.cache import FrameCache, decode_frame
from duvio.errors import DataFormatError


def _images(root):
    files = locate_sequence(root, 1)
    return read_image_csv(files.image_csv, files.image_dir)


def test_cache_holds_the_decoded_resized_frames(tiny_dataset, tmp_path):
    images = _images(tiny_dataset[0])
    frames = FrameCache(tmp_path).load(images, size=(128, 64), progress=False)
    assert frames.shape == (len(images.filenames), 64, 128) and frames.dtype == np.uint8
    np.testing.assert_array_equal(frames[5], decode_frame(images.paths()[5], (128, 64)))
    native = FrameCache(tmp_path).load(images, progress=False)
    assert native.shape[1:] == (512, 640)


def test_cache_is_reused_and_rebuilt_when_the_source_changes(dataset_copy, tmp_path):
    cache = FrameCache(tmp_path / "cache")
    images = _images(dataset_copy)
    first = cache.path_for(images, (64, 32))
    cache.load(images, (64, 32), progress=False)
    built = first.stat().st_mtime_ns
    cache.load(images, (64, 32), progress=False)
    assert first.stat().st_mtime_ns == built  # reused, not rebuilt

    target = images.paths()[3]
    target.write_bytes(images.paths()[4].read_bytes())
    os.utime(target, ns=(built + 10**9, built + 10**9))
    second = cache.path_for(images, (64, 32))
    assert second != first
    frames = cache.load(images, (64, 32), progress=False)
    np.testing.assert_array_equal(frames[3], frames[4])
    assert not first.exists(), "the stale cache is removed"


def test_interrupted_build_leaves_nothing_that_loads(dataset_copy, tmp_path, monkeypatch):
    images = _images(dataset_copy)
    cache = FrameCache(tmp_path / "cache", workers=1)
    real_decode = cache_module.decode_frame
    calls = []

    def failing_decode(path, size):
        calls.append(path)
        if len(calls) > 10:
            raise KeyboardInterrupt
        return real_decode(path, size)

    monkeypatch.setattr(cache_module, "decode_frame", failing_decode)
    with pytest.raises(KeyboardInterrupt):
        cache.load(images, (64, 32), progress=False)
    assert list((tmp_path / "cache").iterdir()) == []
    monkeypatch.setattr(cache_module, "decode_frame", real_decode)
    assert cache.load(images, (64, 32), progress=False).shape[0] == len(images.filenames)


def test_undecodable_frame_names_the_file(dataset_copy, tmp_path):
    images = _images(dataset_copy)
    broken = dataset_copy / HARBOR.raw_archive_folder(1) / "raw_data" / HARBOR.images_folder(1) / "frame000009.png"
    broken.write_bytes(broken.read_bytes()[:60])  # a PNG signature, then a truncated stream
    with pytest.raises(DataFormatError, match=r"frame000009\.png: cannot decode"):
        FrameCache(tmp_path / "cache").load(images, (64, 32), progress=False)
