"""The frame cache: equal to decoding, reused, rebuilt on change, never loaded half-written."""

import os
import signal
import subprocess
import sys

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


_KILLED_BUILD = """
import os, signal, sys
from duvio.data import cache
from duvio.data.aqualoc import locate_sequence, read_image_csv
real, decoded = cache.decode_frame, []
def decode_then_die(path, size):
    decoded.append(path)
    if len(decoded) == 3:  # mid-build: its temporary file written in part, not yet renamed
        os.kill(os.getpid(), signal.SIGKILL)
    return real(path, size)
cache.decode_frame = decode_then_die
files = locate_sequence(sys.argv[1], 1)
cache.FrameCache(sys.argv[2], workers=1).load(read_image_csv(files.image_csv, files.image_dir), (64, 32), progress=False)
"""


def test_what_a_killed_build_left_is_removed_by_the_next(dataset_copy, tmp_path):
    folder = tmp_path / "cache"
    writer = subprocess.Popen([sys.executable, "-c", _KILLED_BUILD, str(dataset_copy), str(folder)])
    assert writer.wait(timeout=120) == -signal.SIGKILL
    assert [p.name for p in folder.glob(".*.tmp-*")] == [f".{FrameCache(folder).path_for(_images(dataset_copy), (64, 32)).name}.tmp-{writer.pid}"]
    frames = FrameCache(folder).load(_images(dataset_copy), (64, 32), progress=False)
    assert frames.shape[0] == len(_images(dataset_copy).filenames)
    assert [p.suffix for p in folder.iterdir()] == [".npy"]  # the leftover is gone


def test_a_truncated_cache_is_rebuilt(dataset_copy, tmp_path, caplog):
    cache = FrameCache(tmp_path / "cache")
    images = _images(dataset_copy)
    expected = np.array(cache.load(images, (64, 32), progress=False))
    path = cache.path_for(images, (64, 32))
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with caplog.at_level("WARNING", logger="duvio.data.cache"):
        again = cache.load(images, (64, 32), progress=False)
    np.testing.assert_array_equal(again, expected)
    assert any("truncated or damaged frame cache, rebuilding it" in r.getMessage() for r in caplog.records)


def test_a_full_disk_is_an_error_naming_the_space_and_the_cache_builds_once_there_is_room(tiny_dataset, small_disk):
    images = _images(tiny_dataset[0])
    disk = small_disk(4 * 2**20)  # the native frames need 36 x 640 x 512 bytes, about 11.3 MiB
    with pytest.raises(OSError, match=r"frame cache of .* needs 11.3 MiB, 4.0 MiB free") as raised:
        FrameCache(disk).ensure(images, None, progress=False)
    assert raised.value.filename == str(disk)
    assert list(disk.iterdir()) == []  # nothing half-written left
    roomy = small_disk(32 * 2**20, "roomy")
    frames = FrameCache(roomy).load(images, None, progress=False)
    np.testing.assert_array_equal(frames[3], decode_frame(images.paths()[3], None))


def test_the_cache_reserves_its_space_before_mapping_it(tiny_dataset, small_disk, monkeypatch):
    """Past the free-space check (another writer filled the disk), writing a sparse map would die of SIGBUS."""
    images = _images(tiny_dataset[0])
    disk = small_disk(4 * 2**20)
    monkeypatch.setattr(cache_module, "require_space", lambda *args: None)
    with pytest.raises(OSError, match=r"No space left on device: reserving 11.3 MiB") as raised:
        FrameCache(disk).ensure(images, None, progress=False)
    assert raised.value.filename.startswith(str(disk)) and list(disk.iterdir()) == []


def test_a_frame_of_another_size_than_the_calibration_is_refused_before_caching(dataset_copy, tmp_path):
    import cv2

    from duvio.config import DataConfig
    from duvio.data.datamodule import SequenceStore
    from duvio.data.sync import load_sequence

    images = _images(dataset_copy)
    odd = images.paths()[7]
    cv2.imwrite(str(odd), cv2.resize(cv2.imread(str(odd), cv2.IMREAD_GRAYSCALE), (320, 256)))
    sequence = load_sequence(dataset_copy, 1)
    store = SequenceStore(DataConfig(root=str(dataset_copy), cache_dir=str(tmp_path / "cache"), cache_size=[64, 32]), progress=False)
    with pytest.raises(DataFormatError, match=rf"{odd.name}: 320 x 256 pixels, but the calibration is for 640 x 512"):
        store.cache_path(sequence)
    assert not list((tmp_path / "cache").glob("*.npy"))
    deliberate = SequenceStore(DataConfig(root=str(dataset_copy), cache_dir=str(tmp_path / "cache"), cache_size=[64, 32],
                                          check_frame_size=False), progress=False)
    assert np.load(deliberate.cache_path(sequence)).shape[1:] == (32, 64)  # resized like the others, on request


def test_a_dataset_at_another_size_than_its_calibration_is_refused(dataset_copy, tmp_path):
    from duvio.config import DataConfig
    from duvio.data.datamodule import SequenceStore
    from duvio.data.sync import load_sequence

    camera = dataset_copy / HARBOR.calibration_folder / HARBOR.camera_yaml
    camera.write_text(camera.read_text().replace("resolution:\n  - 640\n  - 512", "resolution:\n  - 1280\n  - 1024"))
    sequence = load_sequence(dataset_copy, 1)
    assert tuple(sequence.calibration.resolution) == (1280, 1024)
    store = SequenceStore(DataConfig(root=str(dataset_copy), cache_dir=str(tmp_path / "cache"), cache_size=[64, 32]), progress=False)
    with pytest.raises(DataFormatError, match=r"frame000000.png: 640 x 512 pixels, but the calibration is for 1280 x 1024"):
        store.cache_path(sequence)
