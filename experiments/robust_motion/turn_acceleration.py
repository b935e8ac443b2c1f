"""How well an IMU could set the speed in a turn: the centripetal acceleration against the accelerometer's bias.

In a steady turn the body-frame acceleration is ``omega x v``, so the speed is the lateral specific force
over the turn rate. An accelerometer bias and a tilt error are constant in the body frame too, as the
centripetal term is there, so nothing in a steady turn tells them apart: one standard deviation of bias
reads as ``bias / (v * omega)`` of relative speed error, and one degree of tilt as
``g sin(1 deg) / (v * omega)``. Per sequence, from ``duvio-eval``'s ground-truth trajectories, over the
pairs that turn faster than ``--slowest-turn``: the median speed, turn rate and ``v * omega``, and those
two ratios (below the vision's scale error, the IMU could set the scale).

    python experiments/robust_motion/turn_acceleration.py RUN_DIR h92 h97 ... [--accel-bias 0.03] [--scenario original]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from duvio import geometry
from duvio.data.trajectory_files import read_tum
from duvio.synth.imu import INITIAL_ACCEL_BIAS_STD


def turning_pairs(path: Path, slowest_turn_deg_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(K,) speeds (m/s) and turn rates (rad/s) of a TUM trajectory's frame pairs that turn faster than the bound."""
    times, poses = read_tum(path)
    steps = geometry.consecutive_relative_poses(poses)
    dt = np.diff(times)
    speed = np.linalg.norm(steps[:, :3, 3], axis=1) / dt
    turn = geometry.rotation_angle(steps[:, :3, :3]) / dt
    chosen = turn > np.radians(slowest_turn_deg_s)
    return speed[chosen], turn[chosen]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path, help="a duvio-eval run dir (its trajectories/ folder)")
    parser.add_argument("sequences", nargs="+")
    parser.add_argument("--scenario", default="original")
    parser.add_argument("--accel-bias", type=float, default=INITIAL_ACCEL_BIAS_STD, help="accelerometer bias std (m/s^2)")
    parser.add_argument("--slowest-turn", type=float, default=5.0, help="deg/s; slower pairs are left out")
    args = parser.parse_args()
    tilt = np.linalg.norm(geometry.GRAVITY_WORLD) * np.sin(np.radians(1.0))
    print("| sequence | turning pairs | speed (m/s) | turn (deg/s) | v * omega (m/s^2) | bias / (v * omega) | 1 deg tilt / (v * omega) |")
    print("|---|---|---|---|---|---|---|")
    for sequence in args.sequences:
        speed, turn = turning_pairs(args.run_dir / "trajectories" / f"{sequence}_{args.scenario}_gt.tum", args.slowest_turn)
        if not len(speed):
            print(f"| {sequence} | 0 | | | | | |")
            continue
        centripetal = float(np.median(speed * turn))
        print(f"| {sequence} | {len(speed)} | {np.median(speed):.3f} | {np.degrees(np.median(turn)):.1f} | {centripetal:.4f} "
              f"| {args.accel_bias / centripetal:.2f} | {tilt / centripetal:.2f} |")


if __name__ == "__main__":
    main()
