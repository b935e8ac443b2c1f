"""The forward speed a pose checkpoint reads from controlled renders, straight or turning, by speed and altitude.

Each window is rendered through the generator's harbor camera (clean, with sensor noise) over a seabed
of its own, at a fixed altitude, moving ahead at a fixed speed per frame and turning by a fixed yaw per
frame; nothing else moves. The checkpoint's vision (the inertial features masked, the derotation fed
the true rotation) reads each pair's forward motion; the table gives the mean read over
the true speed (1 = right) and its standard deviation. It tells a turn's effect on the reading apart
from speed's and altitude's, which a recorded sequence mixes.

    python experiments/robust_motion/scale_response.py CKPT [--speeds 0.01 0.02] [--altitudes 1.3 2.0] \
        [--turns 0 1 -1] [--windows 8] [--json OUT.json]
"""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from duvio import geometry
from duvio.data.aqualoc import HARBOR_CALIBRATION
from duvio.data.cache import resize_frame
from duvio.data.transforms import to_network_input
from duvio.synth.render import FisheyeCamera, exposure_for_altitude, render_frame
from duvio.synth.seabed import Seabed, make_seabed
from duvio.synth.trajectory import R_BODY_CAMERA
from duvio.tasks.pose import PoseTask

SEABED_TEXELS = 2048
"""Seabed tile per window (8 m at 4 mm texels: a window of 11 frames at 0.04 m per frame stays on it)."""


def window_poses(speed: float, turn_deg: float, altitude: float, frames: int, rng: np.random.Generator) -> np.ndarray:
    """(frames, 4, 4) camera-to-world poses: level, ``altitude`` above the seabed, ``speed`` m ahead and
    ``turn_deg`` of yaw per frame (each step along the chord of the turn), from a random start."""
    yaw, xy, turn = rng.uniform(-np.pi, np.pi), rng.uniform(2.0, 6.0, 2), np.radians(turn_deg)
    poses = []
    for _ in range(frames):
        body = Rotation.from_euler("ZYX", [yaw, 0.0, 0.0]).as_matrix()
        poses.append(geometry.make_pose(body @ R_BODY_CAMERA, np.array([*xy, altitude])))
        xy = xy + speed * np.array([np.cos(yaw + turn / 2), np.sin(yaw + turn / 2)])
        yaw += turn
    return np.stack(poses)


@torch.no_grad()
def forward_reads(task: PoseTask, camera: FisheyeCamera, seabed: Seabed, poses: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """(T-1,) the forward motion the network reads from one window rendered over ``seabed`` (camera x, m per frame)."""
    image_size = tuple(task.frames["image_size"])
    stored = tuple(task.frames.get("cache_size") or image_size)
    altitude = np.array([poses[0, 2, 3]])
    frames = [resize_frame(render_frame(camera, seabed, pose, float(exposure_for_altitude(altitude)[0]), rng), stored) for pose in poses]
    window = to_network_input(torch.from_numpy(np.stack(frames))[None, :, None], image_size)
    relative = geometry.pose_to_vector(geometry.consecutive_relative_poses(poses))
    rotation = torch.as_tensor(relative[:, geometry.ROTATION], dtype=torch.float32)[None]
    imu = torch.zeros(1, len(poses) - 1, task.net.inertial.window, 6)  # masked: vision only
    motion, _ = task(window, imu, None, "vision", rotation)
    return motion[0, :, 0].numpy()


def scale_response(task: PoseTask, speeds, altitudes, turns, windows: int, frames: int, seed: int) -> list[dict]:
    """One row per (speed, altitude, turn): the mean forward read over the true speed and its spread.
    Every condition meets the same ``windows`` seabeds, starts and sensor noise, so rows differ by the motion alone."""
    camera = FisheyeCamera(HARBOR_CALIBRATION)
    seabeds = [make_seabed(np.random.default_rng([seed, k]), size=SEABED_TEXELS) for k in range(windows)]
    rows = []
    for speed, altitude, turn in itertools.product(speeds, altitudes, turns):
        reads = []
        for k, seabed in enumerate(seabeds):
            rng = np.random.default_rng([seed, k, 1])
            reads.append(forward_reads(task, camera, seabed, window_poses(speed, turn, altitude, frames, rng), rng))
        reads = np.concatenate(reads)
        rows.append({"speed_m_per_frame": speed, "altitude_m": altitude, "turn_deg_per_frame": turn, "pairs": len(reads),
                     "read_over_true": float(reads.mean() / speed), "sd": float(reads.std() / speed)})
        print(f"| {speed} | {altitude} | {turn} | {rows[-1]['read_over_true']:.3f} | {rows[-1]['sd']:.3f} | {len(reads)} |", flush=True)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("checkpoint", type=Path)
    parser.add_argument("--speeds", type=float, nargs="+", default=[0.02], help="m per frame")
    parser.add_argument("--altitudes", type=float, nargs="+", default=[2.0], help="m above the seabed")
    parser.add_argument("--turns", type=float, nargs="+", default=[0.0, 1.0, -1.0], help="yaw, deg per frame")
    parser.add_argument("--windows", type=int, default=8, help="windows per condition")
    parser.add_argument("--frames", type=int, default=11, help="frames per window (the recipes train on 11)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, help="also write the rows here")
    args = parser.parse_args()
    task, _ = PoseTask.from_checkpoint(args.checkpoint)
    task.eval()
    print(f"{args.checkpoint}, vision only: forward read over true speed\n")
    print("| speed (m/frame) | altitude (m) | turn (deg/frame) | read / true | sd | pairs |\n|---|---|---|---|---|---|")
    rows = scale_response(task, args.speeds, args.altitudes, args.turns, args.windows, args.frames, args.seed)
    if args.json:
        args.json.write_text(json.dumps({"checkpoint": str(args.checkpoint), "modality": "vision", "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
