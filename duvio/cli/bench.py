"""``duvio-bench``: measured speed of duvio's pieces on this machine (numbers for the notes)."""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
import time
from pathlib import Path

from duvio.data.aqualoc import SITES, DataFormatError, get_site
from duvio.data.cache import FrameCache
from duvio.data.sync import load_sequence


def bench_data(root: str, number: int, site: str, size: tuple[int, int] | None) -> dict:
    """Reader and frame-cache timings for one sequence: cold (cache built) and warm (cache reused)."""
    layout = get_site(site)
    started = time.perf_counter()
    sequence = load_sequence(root, number, layout)
    read_s = time.perf_counter() - started
    cache_dir = Path(tempfile.mkdtemp(prefix="duvio-bench-cache-"))
    try:
        cache = FrameCache(cache_dir)
        timings = {}
        for label in ("cold", "warm"):
            started = time.perf_counter()
            frames = cache.load(sequence.images, size, progress=False)
            frames[sequence.frame_rows].sum()  # touch every kept frame
            timings[label] = time.perf_counter() - started
        cache_mb = sum(p.stat().st_size for p in cache_dir.iterdir()) / 2**20
    finally:
        shutil.rmtree(cache_dir)
    return {
        "sequence": sequence.name,
        "frames": sequence.report.frames,
        "resolution": "native" if size is None else f"{size[0]}x{size[1]}",
        "read_and_sync_s": round(read_s, 3),
        "frames_cold_s": round(timings["cold"], 3),
        "frames_warm_s": round(timings["warm"], 3),
        "cache_mib": round(cache_mb, 1),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="duvio-bench", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    data = commands.add_parser("data", help="reader and frame-cache load times for one sequence")
    data.add_argument("root", help="the Harbor_sites_sequences folder or its parent")
    data.add_argument("--sequence", type=int, default=1)
    data.add_argument("--site", default="harbor", choices=sorted(SITES))
    data.add_argument("--size", type=int, nargs=2, metavar=("W", "H"), help="cache resolution (default: native)")
    args = parser.parse_args(argv)
    try:
        result = bench_data(args.root, args.sequence, args.site, tuple(args.size) if args.size else None)
    except DataFormatError as err:
        print(f"duvio-bench: error: {err}", file=sys.stderr)
        return 1
    print(json.dumps(result, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
