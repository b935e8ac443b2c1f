"""Per-sequence summary of a dataset folder (``duvio-data info``)."""

from __future__ import annotations

import os

from duvio.data import aqualoc
from duvio.data.sync import load_sequence
from duvio.errors import DataFormatError

COLUMNS = (
    ("sequence", "sequence", "{}"),
    ("frames", "frames", "{}"),
    ("duration_s", "duration (s)", "{:.1f}"),
    ("imu_rows", "IMU rows", "{}"),
    ("imu_rate_hz", "IMU rate (Hz)", "{:.1f}"),
    ("gt_poses", "GT poses", "{}"),
    ("interpolated_poses", "interpolated", "{}"),
    ("dropped_frames", "dropped frames", "{}"),
    ("path_length_m", "path (m)", "{:.2f}"),
)


def summarize(root: str | os.PathLike, site: str = "harbor") -> list[dict]:
    """One record per sequence found under ``root``, keyed by :data:`COLUMNS`."""
    layout = aqualoc.get_site(site)
    numbers = aqualoc.available_sequences(root, layout)
    if not numbers:
        pattern = layout.image_csv(1).replace(f"_{layout.tag(1)}.", f"_{'N' * layout.number_width}.")
        raise DataFormatError(f"{root}: no {pattern} found")
    rows = []
    for number in numbers:
        sequence = load_sequence(root, number, layout)
        report = sequence.report
        rows.append(
            {
                "sequence": sequence.name,
                "frames": report.frames,
                "duration_s": round(float(report.duration_s), 3),
                "imu_rows": report.imu_rows,
                "imu_rate_hz": round(float(report.imu_rate_hz), 3),
                "gt_poses": report.gt_poses,
                "interpolated_poses": report.interpolated_poses,
                "dropped_frames": report.dropped_frames,
                "path_length_m": round(sequence.path_length_m(), 3),
            }
        )
    return rows


def format_table(rows: list[dict]) -> str:
    """A fixed-width text table of :func:`summarize` records."""
    cells = [[title for _, title, _ in COLUMNS]]
    cells += [[fmt.format(row[key]) for key, _, fmt in COLUMNS] for row in rows]
    widths = [max(len(line[i]) for line in cells) for i in range(len(COLUMNS))]
    lines = ["  ".join(c.rjust(w) for c, w in zip(line, widths)) for line in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)
