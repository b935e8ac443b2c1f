"""Exports for a vehicle: the pose network as one streaming step (a frame pair, the LSTM state in and
out) and the dehazer, as ONNX (run with onnxruntime) and TorchScript; ``duvio-export``.

The step's inputs are fixed in shape (one pair at the checkpoint's image size): ``frames`` (1, 2, C,
H, W) in [0, 1] (C = 1, or 2 for ``dehazer.keep_raw``: the raw frame, then the dehazed one), ``imu``
(1, 1, 11, 6), ``gyro_rotation`` (1, 1, 3) (ignored without the gyro prior), ``h`` and ``c`` (layers,
1, hidden), zeros at the start; outputs ``motion`` (1, 1, 6),
``h_out``, ``c_out``. :class:`duvio.streaming.StreamingVIO` prepares the same inputs.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import torch
from torch import Tensor, nn

from duvio.errors import atomic_path, require_extra
from duvio.models.dehazer import reads_previous_frame
from duvio.tasks.pose import PoseTask

FORMATS = ("onnx", "torchscript")
POSE_INPUTS = ("frames", "imu", "gyro_rotation", "h", "c")
POSE_OUTPUTS = ("motion", "h_out", "c_out")


class PoseStep(nn.Module):
    """One frame pair through the network with the LSTM state passed explicitly (both modalities)."""

    def __init__(self, task: PoseTask) -> None:
        super().__init__()
        self.net = task.net.eval()

    def forward(self, frames: Tensor, imu: Tensor, gyro_rotation: Tensor, h: Tensor, c: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        motion, (h_out, c_out) = self.net(frames, imu, (h, c), "both", gyro_rotation)
        return motion, h_out, c_out


def pose_example(task: PoseTask) -> tuple[Tensor, ...]:
    """Inputs of the right shapes for :class:`PoseStep` (zero state)."""
    width, height = task.frames["image_size"]
    lstm = task.net.lstm
    state = torch.zeros(lstm.num_layers, 1, lstm.hidden_size)
    return torch.rand(1, 2, task.net.frame_channels, height, width), torch.zeros(1, 1, task.net.inertial.window, 6), torch.zeros(1, 1, 3), state, state.clone()


def _export(module: nn.Module, example: tuple[Tensor, ...], path: Path, fmt: str, inputs: tuple[str, ...], outputs: tuple[str, ...]) -> Path:
    with atomic_path(path) as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the tracers' notes on shape checks, constant for a fixed-shape step
        if fmt == "onnx":
            for module_name in ("onnx", "onnxscript"):
                require_extra(module_name, "export", "the ONNX export")
            torch.onnx.export(module, example, str(tmp), input_names=list(inputs), output_names=list(outputs), dynamo=True, external_data=False)
        else:
            torch.jit.save(torch.jit.trace(module, example), str(tmp))
    return path


def export_task(task: PoseTask, out_dir: Path, formats: tuple[str, ...] = FORMATS) -> list[Path]:
    """Writes ``pose_step.onnx`` / ``pose_step.pt`` and, with a dehazer, ``dehazer.onnx`` / ``dehazer.pt``:
    ``degraded`` (1, 1, H, W) in, ``dehazed`` out, and a second input ``previous``, the raw frame before it,
    for a dehazer that reads the previous frame."""
    unknown = sorted(set(formats) - set(FORMATS))
    if unknown:
        raise ValueError(f"unknown export formats {unknown}; known: {FORMATS}")
    task = task.cpu().eval()
    suffix = {"onnx": ".onnx", "torchscript": ".pt"}
    written = []
    for fmt in formats:
        written.append(_export(PoseStep(task), pose_example(task), Path(out_dir) / f"pose_step{suffix[fmt]}", fmt, POSE_INPUTS, POSE_OUTPUTS))
        if task.dehazer is not None:
            frame = pose_example(task)[0][:, 0, :1]
            inputs = ("degraded", "previous") if reads_previous_frame(task.dehazer) else ("degraded",)
            example = (frame, frame.clone())[: len(inputs)]  # two tensors: an exporter would merge one passed twice
            written.append(_export(task.dehazer, example, Path(out_dir) / f"dehazer{suffix[fmt]}", fmt, inputs, ("dehazed",)))
    return written
