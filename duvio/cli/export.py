"""``duvio-export --ckpt CKPT --out OUT [--format onnx torchscript]``: the pose network's streaming step and the dehazer for a vehicle."""

from __future__ import annotations

import sys
from pathlib import Path

from duvio.cli import command_parser, user_errors
from duvio.deploy import FORMATS, export_task
from duvio.tasks.pose import PoseTask


def main(argv: list[str] | None = None) -> int:
    parser = command_parser("duvio-export", __doc__)
    parser.add_argument("--ckpt", required=True, type=Path, help="a duvio-train checkpoint (or a released one)")
    parser.add_argument("--out", required=True, type=Path, help="folder that receives the exported files")
    parser.add_argument("--format", nargs="+", choices=FORMATS, default=list(FORMATS))
    args = parser.parse_args(argv)
    with user_errors("duvio-export"):
        task, _ = PoseTask.from_checkpoint(args.ckpt)
        for path in export_task(task, args.out, tuple(args.format)):
            print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
