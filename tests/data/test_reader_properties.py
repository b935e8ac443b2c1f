"""Property tests of the AQUALOC reader: whatever a damaged file holds, the answer is either the
file's own content or the project's error naming the file (and the line), never a traceback."""

import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from duvio.data import aqualoc
from duvio.data.aqualoc import HARBOR
from duvio.data.cache import FrameCache, decode_frame
from duvio.data.sync import load_sequence
from duvio.errors import DataFormatError

PROPERTIES = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
ROW_TEXT = st.text(alphabet="0123456789,.-+eE naif#", max_size=120)
"""Rows made of what numbers and CSVs are made of (no line breaks: those make two rows)."""


def _raw(root: Path, number: int = 1) -> Path:
    return root / HARBOR.raw_archive_folder(number) / "raw_data"


def _written(folder: Path, text: str, name: str) -> Path:
    path = folder / name  # rewritten by every example: tmp_path lasts the whole test
    path.write_text(text)
    return path


@PROPERTIES
@given(row=ROW_TEXT, where=st.floats(0.0, 1.0))
def test_a_malformed_imu_row_is_read_as_written_or_refused_naming_the_file(tiny_dataset, tmp_path, row, where):
    lines = (_raw(tiny_dataset[0]) / HARBOR.imu_csv(1)).read_text().splitlines()
    index = 1 + int(where * (len(lines) - 2))
    lines[index] = row
    path = _written(tmp_path, "\n".join(lines) + "\n", HARBOR.imu_csv(1))
    try:
        imu = aqualoc.read_imu_csv(path)
    except DataFormatError as err:
        assert re.match(rf"{re.escape(str(path))}(:\d+)?: ", str(err)), err
        return
    if row.strip():  # accepted: then the row's first seven fields were valid and are read exactly
        fields = [float(f) for f in row.split(",")[:7]]
        k = int(np.flatnonzero(imu.timestamps_ns == int(round(float(row.split(",")[0]))))[0])
        np.testing.assert_array_equal(np.hstack([imu.gyro[k], imu.accel[k]]), fields[1:])


@PROPERTIES
@given(order=st.permutations(range(12)))
def test_shuffled_frame_timestamps_are_refused_naming_a_line(tiny_dataset, tmp_path, order):
    lines = (_raw(tiny_dataset[0]) / HARBOR.image_csv(1)).read_text().splitlines()
    head = [lines[1 + i] for i in order]
    path = _written(tmp_path, "\n".join([lines[0], *head, *lines[13:]]) + "\n", HARBOR.image_csv(1))
    if list(order) == sorted(order):
        assert len(aqualoc.read_image_csv(path, path.parent, check_files=False).timestamps_ns) == len(lines) - 1
        return
    with pytest.raises(DataFormatError, match=rf"{re.escape(str(path))}:\d+: timestamp \d+ goes back"):
        aqualoc.read_image_csv(path, path.parent, check_files=False)


@PROPERTIES
@given(content=st.binary(max_size=2000))
def test_random_bytes_as_a_frame_are_refused_naming_the_file(tmp_path, content):
    path = _written(tmp_path, "", "frame000000.png")
    path.write_bytes(content)
    with pytest.raises(DataFormatError, match=re.escape(str(path))):
        decode_frame(path, (64, 32))


@PROPERTIES
@given(content=st.binary(max_size=200))
def test_random_bytes_as_a_listed_frame_are_refused_before_training(dataset_copy, tmp_path, content):
    frame = _raw(dataset_copy) / HARBOR.images_folder(1) / "frame000003.png"
    frame.write_bytes(content)
    with pytest.raises(DataFormatError, match=r"frame000003\.png"):
        sequence = load_sequence(dataset_copy, 1)  # the PNG signature and header are checked here,
        FrameCache(tmp_path / "cache").ensure(sequence.images, (64, 32), progress=False)  # the rest when cached


@pytest.mark.parametrize("which", ["image_csv", "imu_csv", "groundtruth"])
def test_an_empty_file_is_refused_naming_it(dataset_copy, which):
    path = {
        "image_csv": _raw(dataset_copy) / HARBOR.image_csv(1),
        "imu_csv": _raw(dataset_copy) / HARBOR.imu_csv(1),
        "groundtruth": dataset_copy / HARBOR.groundtruth_folder / HARBOR.groundtruth_file(1),
    }[which]
    path.write_bytes(b"")
    with pytest.raises(DataFormatError, match=re.escape(path.name)):
        load_sequence(dataset_copy, 1)
