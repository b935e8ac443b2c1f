"""``duvio-data``: inspect an AQUALOC-format dataset, preview the scenarios, export degraded copies."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch
from torchvision.utils import save_image

from duvio.cli import command_parser, user_errors
from duvio.data import aqualoc
from duvio.data.aqualoc import SITES, get_site
from duvio.data.cache import decode_frame
from duvio.data.export import FORMATS, export_degraded
from duvio.data.rosbag import import_bag
from duvio.data.summary import format_table, summarize
from duvio.data.sync import load_sequence
from duvio.data.transforms import to_network_input
from duvio.errors import DataFormatError
from duvio.scenarios import SCENARIOS
from duvio.visualization import scenario_grid, turbid_term_columns


def _info(args: argparse.Namespace) -> None:
    rows = summarize(args.root, args.site)
    print(json.dumps(rows, indent=2) if args.json else format_table(rows))


def _preview(args: argparse.Namespace) -> None:
    sequence = load_sequence(args.root, args.sequence, aqualoc.get_site(args.site))
    rows = sequence.frame_rows[args.start : args.start + args.seq_len]
    if len(rows) < 2:
        raise DataFormatError(f"{sequence.name}: no window of {args.seq_len} frames starts at frame {args.start}")
    paths = sequence.images.paths()
    window = torch.from_numpy(np.stack([decode_frame(paths[r], None) for r in rows]))[:, None]
    grid = scenario_grid(to_network_input(window, tuple(args.size)), severity=args.severity, seed=args.seed,
                         turbid_terms=args.terms)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    save_image(grid, out)
    turbid = " | ".join(label for label, _ in turbid_term_columns(args.severity)) if args.terms else "turbid"
    print(f"wrote {out}: clean | distortion | {turbid}, frames {args.start}..{args.start + len(rows) - 1} of {sequence.name}")


def _degrade(args: argparse.Namespace) -> None:
    target = export_degraded(
        args.root, args.sequence, args.out, args.scenario, args.severity, args.seed, args.window, args.site, fmt=args.format
    )
    print(f"wrote {target} ({args.scenario}, sequence {args.sequence}, {args.format})")


def _import_bag(args: argparse.Namespace) -> None:
    raw = import_bag(Path(args.bag), Path(args.out), args.sequence, get_site(args.site), args.image_topic, args.imu_topic)
    print(f"wrote {raw} (frames, their CSV and the IMU CSV; add the site's calibration and ground-truth files to read it)")


def main(argv: list[str] | None = None) -> int:
    parser = command_parser("duvio-data", __doc__)
    commands = parser.add_subparsers(dest="command", required=True)

    info = commands.add_parser("info", help="one row per sequence: frames, IMU, ground truth, path length")
    info.add_argument("--root", required=True, help="the Harbor_sites_sequences folder or its parent")
    info.add_argument("--json", action="store_true", help="print a JSON list of objects instead of a table")
    info.set_defaults(run=_info)

    preview = commands.add_parser("preview", help="render clean | distortion | turbid for one window to a PNG")
    preview.add_argument("--root", required=True, help="the dataset folder")
    preview.add_argument("--sequence", type=int, default=1)
    preview.add_argument("--start", type=int, default=0, help="first frame of the window (kept frames)")
    preview.add_argument("--seq-len", type=int, default=11)
    preview.add_argument("--size", type=int, nargs=2, default=[512, 256], metavar=("W", "H"))
    preview.add_argument("--out", default="outputs/scenarios.png")
    preview.add_argument("--terms", action=argparse.BooleanOptionalAction, default=True,
                         help="show turbid term by term: the medium, then forward scatter, marine snow, low light added")
    preview.set_defaults(run=_preview)

    degrade = commands.add_parser("degrade", help="write a degraded copy of a sequence: AQUALOC layout, EuRoC ASL or ROS 1 bag")
    degrade.add_argument("--root", required=True, help="the dataset folder")
    degrade.add_argument("--out", required=True, help="folder that receives the copy (its site folder, its mav0 folder, or its bag)")
    degrade.add_argument("--sequence", type=int, required=True)
    degrade.add_argument("--scenario", required=True, help=f"one of {sorted(SCENARIOS)} or a '+' composition")
    degrade.add_argument("--window", type=int, default=11, help="frames that share one medium and warp")
    degrade.add_argument("--format", choices=FORMATS, default="aqualoc", help="aqualoc (default), euroc or rosbag")
    degrade.set_defaults(run=_degrade)

    bag = commands.add_parser("import-bag", help="read a ROS 1 bag's camera and IMU messages into the AQUALOC layout")
    bag.add_argument("--bag", required=True, help="the ROS 1 bag")
    bag.add_argument("--out", required=True, help="folder that receives the site folder")
    bag.add_argument("--sequence", type=int, required=True, help="the number the imported sequence gets")
    bag.add_argument("--image-topic", help="default: the bag's only sensor_msgs/Image topic")
    bag.add_argument("--imu-topic", help="default: the bag's only sensor_msgs/Imu topic")
    bag.set_defaults(run=_import_bag)

    for command in (preview, degrade):
        command.add_argument("--severity", type=float, default=None, help="in [0, 1] (default: the paper's)")
        command.add_argument("--seed", type=int, default=0)
    for command in (info, preview, degrade, bag):
        command.add_argument("--site", default="harbor", choices=sorted(SITES))

    args = parser.parse_args(argv)
    with user_errors("duvio-data"):
        args.run(args)
    return 0


if __name__ == "__main__":
    sys.exit(main())
