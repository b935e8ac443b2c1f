"""``duvio-release --ckpt RUN/checkpoints/last.ckpt --out OUT.ckpt``: a pose checkpoint's weights and hyperparameters
only (what ``duvio-eval`` and ``init_from=`` need), written atomically."""

from __future__ import annotations

import sys
from pathlib import Path

from duvio.cli import command_parser, user_errors
from duvio.training.release import release


def main(argv: list[str] | None = None) -> int:
    parser = command_parser("duvio-release", __doc__)
    parser.add_argument("--ckpt", required=True, type=Path, help="a duvio-train checkpoint")
    parser.add_argument("--out", required=True, type=Path, help="the released file")
    args = parser.parse_args(argv)
    with user_errors("duvio-release"):
        released = release(args.ckpt, args.out)
    size = args.out.stat().st_size / 2**20
    print(f"wrote {args.out} ({size:.1f} MiB, epoch {released.get('epoch')}, step {released.get('global_step')})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
