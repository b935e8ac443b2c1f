"""``duvio-data``: inspect an AQUALOC-format dataset folder."""

from __future__ import annotations

import argparse
import json
import sys

from duvio.data.aqualoc import SITES, DataFormatError
from duvio.data.summary import format_table, summarize


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="duvio-data", description=__doc__)
    commands = parser.add_subparsers(dest="command", required=True)
    info = commands.add_parser("info", help="one row per sequence: frames, IMU, ground truth, path length")
    info.add_argument("root", help="the Harbor_sites_sequences folder or its parent")
    info.add_argument("--json", action="store_true", help="print a JSON list of objects instead of a table")
    info.add_argument("--site", default="harbor", choices=sorted(SITES))
    args = parser.parse_args(argv)
    try:
        rows = summarize(args.root, args.site)
    except DataFormatError as err:
        print(f"duvio-data: error: {err}", file=sys.stderr)
        return 1
    print(json.dumps(rows, indent=2) if args.json else format_table(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
