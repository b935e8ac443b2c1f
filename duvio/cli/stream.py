"""``duvio-stream --ckpt CKPT --root ROOT --sequence N [--realtime] [--symmetric-window 11] [--out EST.tum]``: replays a recorded sequence
through :class:`duvio.streaming.StreamingVIO` (frames decoded as they come, IMU samples in time order)
and reports the latency per frame."""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

from duvio.cli import command_parser, user_errors
from duvio.data import aqualoc
from duvio.data.cache import decode_frame
from duvio.data.trajectory_files import write_tum
from duvio.hardware import resolve_device
from duvio.streaming import StreamingVIO


def replay(stream: StreamingVIO, files: aqualoc.SequenceFiles, realtime: bool, progress: bool = True) -> list:
    """Feeds a sequence's frames and IMU samples in the order of their times on the IMU clock."""
    images = aqualoc.read_image_csv(files.image_csv, files.image_dir)
    imu = aqualoc.read_imu_csv(files.imu_csv)
    frame_on_imu_clock = images.timestamps_ns + stream.shift_ns
    events = sorted([(int(t), 0, k) for k, t in enumerate(imu.timestamps_ns)] + [(int(t), 1, k) for k, t in enumerate(frame_on_imu_clock)])
    start_wall, start_data, steps = time.perf_counter(), events[0][0], []
    paths = images.paths()
    for stamp, kind, k in tqdm(events, desc=f"stream {files.name}", disable=not progress, mininterval=1.0):
        if realtime:
            time.sleep(max(0.0, (stamp - start_data) / 1e9 - (time.perf_counter() - start_wall)))
        if kind == 0:
            steps += stream.add_imu(int(imu.timestamps_ns[k]), imu.gyro[k], imu.accel[k])
        else:
            steps += stream.add_frame(int(images.timestamps_ns[k]), decode_frame(paths[k], None))
    return steps + stream.flush()


def main(argv: list[str] | None = None) -> int:
    parser = command_parser("duvio-stream", __doc__)
    parser.add_argument("--ckpt", required=True, type=Path, help="a duvio-train checkpoint (or a released one)")
    parser.add_argument("--root", required=True, type=Path, help="the AQUALOC folder")
    parser.add_argument("--sequence", type=int, required=True)
    parser.add_argument("--site", default="harbor", choices=sorted(aqualoc.SITES))
    parser.add_argument("--realtime", action="store_true", help="wait for each sample's time, as on the vehicle")
    parser.add_argument("--device", default="auto", help="auto (cuda when available), cpu or cuda")
    parser.add_argument("--bf16", action="store_true", help="bfloat16 autocast (faster on CUDA and CPUs with bf16 units)")
    parser.add_argument("--out", type=Path, help="a TUM file for the streamed trajectory (camera clock)")
    parser.add_argument("--symmetric-window", type=int, metavar="N",
                        help="also play each N-frame window backwards (causal time symmetry, a window's latency; "
                             "duvio-eval time_symmetric=window with data.seq_len=N)")
    args = parser.parse_args(argv)
    with user_errors("duvio-stream"):
        files = aqualoc.locate_sequence(args.root, args.sequence, aqualoc.get_site(args.site))
        calibration = aqualoc.read_calibration(files.camera_yaml, files.imu_camera_yaml)
        device = resolve_device(args.device)
        stream = StreamingVIO.from_checkpoint(args.ckpt, calibration, device=device, bf16=args.bf16, symmetric_window=args.symmetric_window)
        steps = replay(stream, files, args.realtime)
    latency = np.array([s.latency_ms for s in steps[1:]])
    if not len(latency):
        sys.exit("duvio-stream: error: fewer than two frames were streamed (a frame is estimated once IMU samples reach its time: does the IMU cover the frames?)")
    report = {"frames": len(steps), "latency_ms_median": float(np.median(latency)), "latency_ms_p95": float(np.percentile(latency, 95)),
              "latency_ms_max": float(latency.max()), "realtime": args.realtime, "device": str(device), "bf16": args.bf16}
    print(json.dumps(report, indent=2))
    if args.out:
        write_tum(args.out, np.array([s.stamp_ns for s in steps]) / 1e9, np.stack([s.pose for s in steps]))
        print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
