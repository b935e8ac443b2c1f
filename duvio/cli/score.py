"""``duvio-score``: score any system's trajectory against a sequence's ground truth, with duvio-eval's metrics.

Examples::

    duvio-score CameraTrajectory.txt --gt data/synthetic --sequence 1 --align sim3
    duvio-score poses.txt --format kitti --times times.txt --gt h01_original_gt_measured.tum --out scores/
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from duvio.cli import command_parser, user_errors
from duvio.data.aqualoc import SITES
from duvio.data.trajectory_files import FORMATS, read_estimate
from duvio.errors import write_text_atomic
from duvio.evaluation.metrics import ALIGNMENTS
from duvio.evaluation.score import (
    MAX_DIFF_S,
    reference_from_dataset,
    reference_from_tum,
    score,
)

ROWS = (
    ("ATE (m)", "ate_rmse_m"),
    ("RPE per frame, translation (m)", "rpe_trans_m"),
    ("RPE per frame, rotation (deg)", "rpe_rot_deg"),
    ("RPE between measured poses, translation (m)", "gt_rpe_trans_m"),
    ("RPE between measured poses, rotation (deg)", "gt_rpe_rot_deg"),
    ("drift (% of the path)", "drift_pct"),
    ("translation RMSE per third (m)", "trans_rmse_m"),
    ("rotation RMSE per third (deg)", "rot_rmse_deg"),
)


def format_score(metrics: dict) -> str:
    """One metric per line, the per-third RMSEs side by side."""
    cells = {k: " ".join(f"{v:.4f}" for v in metrics[k]) if isinstance(metrics[k], list) else f"{metrics[k]:.4f}" for _, k in ROWS}
    return "\n".join(f"{label:46} {cells[key]}" for label, key in ROWS)


def main(argv: list[str] | None = None) -> int:
    parser = command_parser("duvio-score", __doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("estimate", type=Path, help="the estimated trajectory (camera-to-world poses)")
    parser.add_argument("--gt", required=True, type=Path, help="an AQUALOC folder (with --sequence) or a TUM file of ground truth")
    parser.add_argument("--sequence", type=int, help="the sequence number, with an AQUALOC folder")
    parser.add_argument("--site", default="harbor", choices=sorted(SITES))
    parser.add_argument("--format", choices=FORMATS, help="of the estimate (default: euroc for .csv, else tum)")
    parser.add_argument("--times", type=Path, help="the times file of KITTI poses (seconds, one per line)")
    parser.add_argument("--align", choices=ALIGNMENTS, default="se3", help="se3 (default), sim3 for monocular systems, none")
    parser.add_argument("--max-diff", type=float, default=MAX_DIFF_S, help="largest time difference of an associated pair (s)")
    parser.add_argument("--out", type=Path, help="folder that receives metrics.json")
    args = parser.parse_args(argv)
    if args.gt.is_dir() and args.sequence is None:
        parser.error(f"{args.gt} is a folder: give the sequence number (--sequence N), or a TUM file to --gt")
    with user_errors("duvio-score"):
        times, poses = read_estimate(args.estimate, args.format, args.times)
        reference = reference_from_dataset(args.gt, args.sequence, args.site) if args.gt.is_dir() else reference_from_tum(args.gt)
        metrics, matched = score(times, poses, reference, args.align, args.max_diff)
    print(f"{args.estimate} against {reference.name}: {matched} of {len(reference.times_s)} ground-truth poses "
          f"associated within {args.max_diff} s, {args.align} alignment")
    print(format_score(metrics))
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        write_text_atomic(args.out / "metrics.json", json.dumps(metrics, indent=2))
        print(f"wrote {args.out / 'metrics.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
