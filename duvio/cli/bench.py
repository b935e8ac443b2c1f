"""``duvio-bench [--json] [--parts ...]``: duvio's measured speed on this machine, one run.

Pose training windows/s (plain fp32 eager path and the default path, at the paper's 512 x 256 and at
the quickstart's size, and their ratios), dehazer training frames/s, data pipeline windows/s and its
ratio to the default step, streaming latency per frame (U-VIO, DU-VIO per dehazer backbone), what
streaming costs the machine (``hardware``: CPU time and use, peak RSS; GPU power, use, memory and
temperature through NVML), peak memory, device and threads. Every rate is a median over ``--repeats`` after ``--warmup``.
"""

from __future__ import annotations

import argparse
import json
import logging
import statistics
import sys
import tempfile
from pathlib import Path

import torch

from duvio.benchmark.latency import stream_frames, stream_latency_ms
from duvio.benchmark.pipeline import data_windows_per_s, small_dataset
from duvio.benchmark.timing import matmul_tflops, peak_rss_mb
from duvio.benchmark.training import (
    ABLATION,
    COMPILED,
    DEFAULT,
    PLAIN,
    dehazer_frames_per_s,
    pose_windows_per_s,
)
from duvio.cli import command_parser, user_errors
from duvio.hardware import auto_precision, device_name
from duvio.models.backbones import BACKBONES

PARTS = ("pose", "quickstart", "ablation", "compile", "dehazer", "data", "stream", "hardware")
DEFAULT_PARTS = ("pose", "quickstart", "dehazer", "data", "stream")
QUICKSTART = ["experiment=quickstart"]


def paper_overrides(size: tuple[int, int]) -> list[str]:
    """The paper network (``duvio-train``'s defaults) at ``size``."""
    return ["model=paper", f"data.image_size=[{size[0]},{size[1]}]"]


def quickstart_overrides(size: tuple[int, int] | None) -> list[str]:
    return QUICKSTART + ([f"data.image_size=[{size[0]},{size[1]}]"] if size else [])


def progress(part: str) -> None:
    """Says on stderr which part is being measured (the report itself goes to stdout at the end)."""
    print(f"duvio-bench: measuring {part} ...", file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> dict:
    """Measures the requested parts; returns the report (keys of the issue's ``--json``)."""
    device = torch.device("cuda" if args.device == "auto" and torch.cuda.is_available() else ("cpu" if args.device == "auto" else args.device))
    accelerator = "gpu" if device.type == "cuda" else "cpu"
    size = tuple(args.size)
    timing = {"warmup": args.warmup, "repeats": args.repeats, "accelerator": accelerator}
    report: dict = {"device": device_name(device), "torch_threads": torch.get_num_threads(), "precision_default": auto_precision(accelerator)}
    progress("the matrix-multiply ceilings")
    report["matmul_tflops_fp32"] = matmul_tflops(torch.float32, device, args.matmul_size)
    if auto_precision(accelerator) == "bf16-mixed":
        report["matmul_tflops_bf16"] = matmul_tflops(torch.bfloat16, device, args.matmul_size)
    else:  # emulated bf16 (an AVX2-only CPU) is no ceiling and takes over half an hour at 4096^3
        report["matmul_tflops_bf16"] = "skipped: bf16 is emulated on this device"
    if {"pose", "ablation", "compile"} & set(args.parts):
        progress("pose training")
        paths = (*(ABLATION if "ablation" in args.parts else (PLAIN, DEFAULT)), *((COMPILED,) if "compile" in args.parts else ()))
        for path in paths:
            report[f"pose_train_windows_per_s_{path.name}"] = pose_windows_per_s(paper_overrides(size), path, args.batch_size, **timing)
        report["pose_train_speedup"] = report["pose_train_windows_per_s_default"] / report["pose_train_windows_per_s_plain"]
        report["pose_batch_size"], report["pose_size"] = args.batch_size, f"{size[0]}x{size[1]}"
    if "quickstart" in args.parts:
        progress("quickstart training")
        overrides = quickstart_overrides(args.quickstart_size)
        for path in (PLAIN, DEFAULT):
            report[f"pose_train_windows_per_s_{path.name}_quickstart"] = pose_windows_per_s(overrides, path, args.quickstart_batch_size, **timing)
        report["pose_train_speedup_quickstart"] = (
            report["pose_train_windows_per_s_default_quickstart"] / report["pose_train_windows_per_s_plain_quickstart"]
        )
    if "dehazer" in args.parts:
        progress("dehazer training")
        overrides = [f"dehazer/backbone={args.dehazer_backbone}", f"data.image_size=[{size[0]},{size[1]}]"]
        report["dehazer_train_frames_per_s"] = dehazer_frames_per_s(overrides, DEFAULT, args.dehazer_batch_size, **timing)
        report["dehazer_backbone"] = args.dehazer_backbone
    if "data" in args.parts:
        progress("the data pipeline")
        with tempfile.TemporaryDirectory(prefix="duvio-bench-data-") as scratch:
            root = args.root or small_dataset(Path(scratch))
            report.update(data_windows_per_s(root, size, args.data_batch_size, args.workers, args.data_batches, args.scenario, args.sequences, device))
        if "pose_train_windows_per_s_default" in report:
            report["data_over_step_ratio"] = report["data_windows_per_s"] / report["pose_train_windows_per_s_default"]
    if "stream" in args.parts:
        progress("streaming latency")
        bf16 = auto_precision(accelerator) == "bf16-mixed"
        stream = {"frames": args.stream_frames, "warmup": args.warmup + 1, "device": device, "bf16": bf16}
        report["stream_latency_ms_uvio"] = stream_latency_ms(paper_overrides(size), None, **stream)
        for backbone in args.backbones:
            report[f"stream_latency_ms_duvio_{backbone}"] = stream_latency_ms(paper_overrides(size), backbone, **stream)
        fastest = min(args.backbones, key=lambda b: report[f"stream_latency_ms_duvio_{b}"])
        report["stream_latency_ms_duvio"], report["stream_backbone"] = report[f"stream_latency_ms_duvio_{fastest}"], fastest
        report["stream_bf16"] = bf16
    if "hardware" in args.parts:
        progress("what streaming costs (hardware)")
        report.update(hardware(paper_overrides(size), args.dehazer_backbone, args.hardware_frames, args.warmup + 1, device,
                               auto_precision(accelerator) == "bf16-mixed"))
    report["peak_rss_mb"] = peak_rss_mb()
    if device.type == "cuda":
        report["peak_gpu_memory_mb"] = torch.cuda.max_memory_allocated(device) / 2**20
    return report


def hardware(overrides: list[str], backbone: str, frames: int, warmup: int, device: torch.device, bf16: bool) -> dict:
    """Table IV: U-VIO and DU-VIO (``backbone`` dehazer) streaming ``frames`` frames: time per frame,
    the whole run's time, and what it cost (CPU time and use, peak RSS; GPU power, use, memory and
    temperature through NVML on CUDA)."""
    report: dict = {"hardware_frames": frames - warmup - 1}
    for name, dehazer in (("uvio", None), ("duvio", backbone)):
        latencies, cost = stream_frames(overrides, dehazer, frames, warmup, device, bf16)
        report[f"hardware_{name}_ms_per_frame"] = statistics.median(latencies)
        report.update({f"hardware_{name}_{key}": value for key, value in cost.items()})
    return report


def table(report: dict) -> str:
    """The report as a two-column Markdown table."""
    rows = [f"| {key} | {value:.3g} |" if isinstance(value, float) else f"| {key} | {value} |" for key, value in report.items()]
    return "\n".join(["| measure | value |", "|---|---|", *rows])


def main(argv: list[str] | None = None) -> int:
    parser = command_parser("duvio-bench", __doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", action="store_true", help="print the report as JSON instead of a table")
    parser.add_argument("--parts", nargs="+", choices=PARTS, default=list(DEFAULT_PARTS),
                        help=f"what to measure (default: {' '.join(DEFAULT_PARTS)}; ablation: each optimisation alone; compile: the default path with torch.compile)")
    parser.add_argument("--device", default="auto", help="auto, cpu or cuda")
    parser.add_argument("--size", type=int, nargs=2, default=[512, 256], metavar=("W", "H"), help="frames of the paper-sized parts")
    parser.add_argument("--batch-size", type=int, default=2, help="windows per pose training batch at --size")
    parser.add_argument("--quickstart-size", type=int, nargs=2, metavar=("W", "H"), help="default: the quickstart preset's")
    parser.add_argument("--quickstart-batch-size", type=int, default=8, help="the quickstart preset's batch")
    parser.add_argument("--dehazer-backbone", default="mobilenet_v2", choices=BACKBONES)
    parser.add_argument("--dehazer-batch-size", type=int, default=4)
    parser.add_argument("--root", help="dataset for the data part (default: a generated 200-frame sequence)")
    parser.add_argument("--sequences", type=int, nargs="+", default=[2], help="sequences of --root for the data part")
    parser.add_argument("--scenario", default="turbid", help="the data part's training scenario")
    parser.add_argument("--data-batch-size", type=int, default=16, help="the default config's batch")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--data-batches", type=int, default=8)
    parser.add_argument("--backbones", nargs="+", choices=BACKBONES, default=["mobilenet_v2", "densenet121"], help="dehazers to stream with")
    parser.add_argument("--stream-frames", type=int, default=25)
    parser.add_argument("--hardware-frames", type=int, default=100, help="frames streamed by the hardware part (Table IV)")
    parser.add_argument("--matmul-size", type=int, default=4096, help="side of the matrices of the peak-rate measure")
    parser.add_argument("--warmup", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args(argv)
    for name in ("lightning.pytorch", "lightning.fabric"):  # the Trainer's start-up lines, once per measured part
        logging.getLogger(name).setLevel(logging.WARNING)
    with user_errors("duvio-bench"):
        report = run(args)
    print(json.dumps(report, indent=2) if args.json else table(report))
    return 0


if __name__ == "__main__":
    sys.exit(main())
