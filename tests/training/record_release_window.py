"""Records what the released checkpoint answers on one fixed window (tests/training/release_window.json).

Run once per release: ``python -m tests.training.record_release_window``; the test compares against it.
"""

from __future__ import annotations

import json
from pathlib import Path

import torch

from duvio.tasks.pose import PoseTask

REPO = Path(__file__).resolve().parents[2]
RELEASED = REPO / "experiments" / "motion_from_images" / "uvio_motion.ckpt"
RECORD = Path(__file__).with_name("release_window.json")


def fixed_window(task: PoseTask) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Three frames, their IMU and gyro rotations, drawn from a fixed seed at the release's size."""
    width, height = task.frames["image_size"]
    generator = torch.Generator().manual_seed(20261217)
    frames = torch.rand(1, 3, 1, height, width, generator=generator)
    imu = torch.randn(1, 2, task.net.inertial.window, 6, generator=generator)
    gyro = 0.01 * torch.randn(1, 2, 3, generator=generator)
    return frames, imu, gyro


@torch.no_grad()
def motions(task: PoseTask) -> list[list[float]]:
    """(2, 6) relative poses of the fixed window, fp32, eval mode."""
    frames, imu, gyro = fixed_window(task)
    prediction, _ = task.eval()(frames, imu, gyro_rotation=gyro)
    return prediction[0].tolist()


if __name__ == "__main__":
    task = PoseTask.load_from_checkpoint(RELEASED, map_location="cpu", weights_only=True)
    RECORD.write_text(json.dumps({"checkpoint": RELEASED.name, "motions": motions(task)}, indent=2) + "\n")
    print(f"wrote {RECORD}")
