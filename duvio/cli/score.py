"""``duvio-score``: score any system's trajectory against a sequence's ground truth, with duvio-eval's metrics.

Examples::

    duvio-score CameraTrajectory.txt --gt data/synthetic --sequence 1 --align sim3
    duvio-score poses.txt --format kitti --times times.txt --gt h01_original_gt_measured.tum --out scores/
    duvio-score vins_result.csv --gt export/h01 --frame body           # a EuRoC export: one clock
    duvio-score vins_result.csv --gt data/synthetic --sequence 1 --frame body --t-offset 0.0404
    duvio-score f_h01.txt --gt export/h01 --frame body                   # ORB-SLAM3 (inertial): ns stamps, IMU poses
    duvio-score KeyFrameTrajectory.txt --gt data/synthetic --sequence 1 --align sim3 --delta 1 --delta-unit m
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from duvio.cli import command_parser, user_errors
from duvio.data.aqualoc import SITES
from duvio.data.trajectory_files import FORMATS, STAMP_UNITS, guess_format, read_estimate, stamps_in_seconds
from duvio.errors import write_text_atomic
from duvio.evaluation.metrics import ALIGNMENTS, DELTA_UNITS
from duvio.evaluation.score import (
    MAX_DIFF_S,
    body_to_camera,
    reference_from_dataset,
    reference_from_tum,
    score,
    score_figure,
)

ROWS = (
    ("ATE (m)", "ate_rmse_m"),
    ("RPE over the delta, translation (m)", "rpe_trans_m"),
    ("RPE over the delta, rotation (deg)", "rpe_rot_deg"),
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
    parser.add_argument("--gt", required=True, type=Path,
                        help="an AQUALOC folder (with --sequence), a EuRoC ASL folder (mav0, its parent, or a folder of recordings), or a TUM file")
    parser.add_argument("--sequence", type=int, help="the sequence number in a dataset folder (a single EuRoC recording needs none)")
    parser.add_argument("--t-offset", type=float, default=0.0, metavar="S",
                        help="seconds added to the estimate's stamps (an IMU-clock estimate against AQUALOC: minus timeshift_cam_imu)")
    parser.add_argument("--frame", choices=("camera", "body"), default="camera",
                        help="what the estimate's poses are of: the camera (default) or the body / IMU (VINS-Mono, OpenVINS, ORB-SLAM3's IMU modes); body needs a dataset --gt for the extrinsic")
    parser.add_argument("--site", default="harbor", choices=sorted(SITES))
    parser.add_argument("--format", choices=FORMATS, help="of the estimate (default: euroc for .csv, else tum)")
    parser.add_argument("--times", type=Path, help="the times file of KITTI poses (seconds, one per line)")
    parser.add_argument("--stamps", choices=STAMP_UNITS, default="auto",
                        help="unit of a TUM or KITTI estimate's stamps (auto: nanoseconds past 1e11, as ORB-SLAM3's EuRoC examples write)")
    parser.add_argument("--align", choices=ALIGNMENTS, default="se3", help="se3 (default), sim3 for monocular systems, none")
    parser.add_argument("--max-diff", type=float, default=MAX_DIFF_S, help="largest time difference of an associated pair (s)")
    parser.add_argument("--delta", type=float, default=1, help="the RPE's motion length in --delta-unit (default: 1 pose)")
    parser.add_argument("--delta-unit", choices=DELTA_UNITS, default="f",
                        help="f: associated poses (default), m: metres of the ground truth's path, s: seconds")
    parser.add_argument("--out", type=Path, help="folder that receives metrics.json")
    parser.add_argument("--plot", type=Path, metavar="FILE.png",
                        help="the aligned estimate over the ground truth, and its path coloured by its position error")
    args = parser.parse_args(argv)
    with user_errors("duvio-score"):
        times, poses = read_estimate(args.estimate, args.format, args.times)
        if (args.format or guess_format(args.estimate)) != "euroc":
            times, unit = stamps_in_seconds(times, args.stamps)
            if unit == "ns" and args.stamps == "auto":
                print(f"{args.estimate}: stamps read as nanoseconds (--stamps s to override)")
        reference = reference_from_dataset(args.gt, args.sequence, args.site) if args.gt.is_dir() else reference_from_tum(args.gt)
        if args.frame == "body":
            if reference.calibration is None:
                raise ValueError(f"--frame body needs the camera-IMU extrinsic: give a dataset folder to --gt, not {args.gt}")
            poses = body_to_camera(poses, reference.calibration)
        times = times + args.t_offset
        metrics, matched = score(times, poses, reference, args.align, args.max_diff, args.delta, args.delta_unit)
    print(f"{args.estimate} against {reference.name}: {matched} of {len(reference.times_s)} ground-truth poses "
          f"associated within {args.max_diff} s, {args.align} alignment, RPE over {args.delta:g} {args.delta_unit}")
    print(format_score(metrics))
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        write_text_atomic(args.out / "metrics.json", json.dumps(metrics, indent=2))
        print(f"wrote {args.out / 'metrics.json'}")
    if args.plot:
        args.plot.parent.mkdir(parents=True, exist_ok=True)
        score_figure(times, poses, reference, args.estimate.name, args.align, args.max_diff).savefig(args.plot, dpi=100)
        print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
