"""Trajectory files as real recorders write them: extra columns, repeated timestamps."""

from __future__ import annotations

import numpy as np
import pytest

from duvio.data.trajectory_files import read_estimate, read_tum
from duvio.errors import DataFormatError

ROWS = [
    "1311868229.5000 0.1 0.2 0.3 0 0 0 1",
    "1311868229.5760 0.2 0.2 0.3 0 0 0 1",
    "1311868229.5760 9.9 9.9 9.9 0 0 0 1",  # the TUM RGB-D freiburg2_desk kind of row: the stamp again
    "1311868229.6000 0.3 0.2 0.3 0 0 0 1",
    "1311868229.6000 8.8 8.8 8.8 0 0 0 1",
    "1311868229.7000 0.4 0.2 0.3 0 0 0 1",
]


def test_repeated_timestamps_keep_the_first_row_with_one_warning_naming_the_count(tmp_path, caplog):
    path = tmp_path / "groundtruth.txt"
    path.write_text("# timestamp tx ty tz qx qy qz qw\n" + "\n".join(ROWS) + "\n")
    with caplog.at_level("WARNING", logger="duvio.data.trajectory_files"):
        times, poses = read_tum(path)
    np.testing.assert_allclose(times, [1311868229.5, 1311868229.576, 1311868229.6, 1311868229.7])
    np.testing.assert_allclose(poses[:, 0, 3], [0.1, 0.2, 0.3, 0.4])  # the first row of each stamp
    warnings = [r.getMessage() for r in caplog.records]
    assert len(warnings) == 1 and "2 rows repeat the timestamp of the row before (the first at line 4)" in warnings[0]


def test_columns_after_the_eighth_are_ignored_and_fewer_are_refused(tmp_path):
    plain, wide, short = tmp_path / "plain.txt", tmp_path / "openvins.txt", tmp_path / "short.txt"
    rows = [ROWS[0], ROWS[1], ROWS[3]]
    plain.write_text("\n".join(rows) + "\n")
    wide.write_text("\n".join(r + " 0.01 0.0 0.0 0.01 0.0 0.01" for r in rows) + "\n")  # covariance columns
    for a, b in zip(read_tum(plain), read_tum(wide)):
        np.testing.assert_array_equal(a, b)
    short.write_text("\n".join(" ".join(r.split()[:7]) for r in rows) + "\n")
    with pytest.raises(DataFormatError, match=r"short.txt:1: expected at least 8 columns"):
        read_tum(short)


def test_a_timestamp_that_goes_back_is_refused_in_plain_numbers(tmp_path):
    path = tmp_path / "est.csv"
    path.write_text("#timestamp [ns],x,y,z,qw,qx,qy,qz\n2000,0,0,0,1,0,0,0\n1000,0,0,0,1,0,0,0\n")
    with pytest.raises(DataFormatError, match=r"est.csv:3: timestamp 1000.0 goes back \(line 2 has 2000.0\)") as raised:
        read_estimate(path)
    assert "np.float64" not in str(raised.value)
