"""Whole-sequence evaluation: the network with its LSTM state carried across windows, and baselines.

For every (test sequence, scenario) it writes TUM trajectories (evo-readable, the estimate starting
at the first ground-truth pose), a trajectory plot, and the metrics of :mod:`duvio.metrics` for the
model and each baseline:

* ``zero_motion``: predicts no motion;
* ``imu_only``: strapdown integration of the raw IMU from the true initial state;
* ``vision_only`` / ``inertial_only``: the network with the other modality's features masked.
"""

from __future__ import annotations

import json
from contextlib import nullcontext
from pathlib import Path

import numpy as np
import torch
from matplotlib.figure import Figure
from torch.utils.data import default_collate
from tqdm import tqdm

from duvio import geometry
from duvio.atomic import write_text_atomic
from duvio.config import DataConfig, ScenarioConfig
from duvio.data.datamodule import PoseDataModule
from duvio.data.sync import IMU_INTERVALS_PER_FRAME, SyncedSequence
from duvio.inertial import InertialState, strapdown
from duvio.metrics import trajectory_metrics
from duvio.tasks.pose import PoseTask
from duvio.tum import write_tum

NETWORK_RUNS = {"model": "both", "vision_only": "vision", "inertial_only": "inertial"}
BASELINES = ("zero_motion", "imu_only", "vision_only", "inertial_only")


def imu_only(sequence: SyncedSequence) -> np.ndarray:
    """(N-1, 6) relative poses from strapdown integration of the raw IMU, started from the truth."""
    t_ci = sequence.calibration.T_cam_imu
    imu_poses = sequence.poses @ t_ci  # T_wi = T_wc T_ci
    times = (sequence.imu_timestamps_ns - sequence.imu_timestamps_ns[0]) / 1e9
    frame_times = times[::IMU_INTERVALS_PER_FRAME]
    velocity = np.gradient(imu_poses[:3, :3, 3], frame_times[:3], axis=0, edge_order=2)[0]
    initial = InertialState(imu_poses[0, :3, :3], velocity, imu_poses[0, :3, 3])
    states = strapdown(times, sequence.imu[:, :3], sequence.imu[:, 3:], initial)
    at_frames = slice(None, None, IMU_INTERVALS_PER_FRAME)
    camera = geometry.make_pose(states.rotation[at_frames], states.position[at_frames]) @ geometry.invert_pose(t_ci)
    return geometry.pose_to_vector(geometry.consecutive_relative_poses(camera))


@torch.no_grad()
def predict(task: PoseTask, module: PoseDataModule, sequence: int, device: torch.device, bf16: bool) -> dict[str, np.ndarray]:
    """Runs the network over one test sequence, window after window, carrying the LSTM state.

    Returns:
        (N-1, 6) relative poses for each of :data:`NETWORK_RUNS`.
    """
    dataset = module.datasets["test"]
    states = dict.fromkeys(NETWORK_RUNS)
    outputs: dict[str, list[np.ndarray]] = {name: [] for name in NETWORK_RUNS}
    autocast = torch.autocast(device.type, dtype=torch.bfloat16) if bf16 else nullcontext()
    for item in (i for i, (s, _, _) in enumerate(dataset.index) if s == sequence):
        batch = {k: v.to(device) if torch.is_tensor(v) else v for k, v in default_collate([dataset[item]]).items()}
        batch = module.prepare_batch(batch, "test")
        with autocast:
            frames = task.dehaze(batch["frames"])  # once for all runs
            for name, modality in NETWORK_RUNS.items():
                prediction, states[name] = task.net(frames, batch["imu"], states[name], modality, batch["gyro_rotation"])
                outputs[name].append(prediction[0].float().cpu().numpy())
    return {name: np.concatenate(chunks).astype(np.float64) for name, chunks in outputs.items()}


def plot_trajectories(reference: np.ndarray, estimates: dict[str, np.ndarray], title: str) -> Figure:
    """Top view (x, y) of the reference and the chained estimates, scaled to the reference."""
    figure = Figure(figsize=(6, 6))
    axes = figure.add_subplot()
    axes.plot(reference[:, 0, 3], reference[:, 1, 3], "k-", lw=2, label="ground truth")
    for name, poses in estimates.items():
        axes.plot(poses[:, 0, 3], poses[:, 1, 3], lw=1, label=name)
    span = np.ptp(reference[:, :2, 3], axis=0).max() or 1.0
    centre = reference[:, :2, 3].mean(0)
    axes.set_xlim(centre[0] - span, centre[0] + span)
    axes.set_ylim(centre[1] - span, centre[1] + span)
    axes.set_aspect("equal")
    axes.set_xlabel("x (m)")
    axes.set_ylabel("y (m)")
    axes.set_title(title)
    axes.legend(loc="best", fontsize=8)
    figure.tight_layout()
    return figure


def evaluate(
    task: PoseTask,
    data: DataConfig,
    scenarios: list[str],
    out_dir: Path,
    severity: float | None = None,
    seed: int = 0,
    device: torch.device = torch.device("cpu"),
    bf16: bool = False,
    writer=None,
    progress: bool = True,
) -> dict:
    """Evaluates ``task`` on ``data.test_sequences`` under each scenario; writes into ``out_dir``.

    Returns:
        ``{sequence: {scenario: {"model": metrics, baseline: metrics, ...}}}``, also in ``metrics.json``.
    """
    task = task.to(device).eval()
    results: dict = {}
    trajectories = out_dir / "trajectories"
    plots = out_dir / "plots"
    plots.mkdir(parents=True, exist_ok=True)
    jobs = [(scenario, n) for scenario in scenarios for n in data.test_sequences]
    bar = tqdm(total=len(jobs), desc="evaluate", disable=not progress)
    for scenario in scenarios:
        module = PoseDataModule(data, ScenarioConfig(test=scenario, severity=severity, seed=seed), progress, splits=("test",))
        module.prepare_data()
        module.setup("test")
        for index, sequence in enumerate(module.store.load(list(data.test_sequences))):
            relative = predict(task, module, index, device, bf16)
            relative["zero_motion"] = np.zeros_like(relative["model"])
            relative["imu_only"] = imu_only(sequence)
            reference, measured = sequence.poses, np.flatnonzero(sequence.has_groundtruth)
            results.setdefault(sequence.name, {})[scenario] = {
                name: trajectory_metrics(relative[name], reference, measured) for name in ("model", *BASELINES)
            }
            times = sequence.timestamps_ns / 1e9
            chained = {name: geometry.chain(reference[0], geometry.vector_to_pose(r)) for name, r in relative.items()}
            write_tum(trajectories / f"{sequence.name}_{scenario}_gt.tum", times, reference)
            write_tum(trajectories / f"{sequence.name}_{scenario}_est.tum", times, chained["model"])
            for name in BASELINES:
                write_tum(trajectories / f"{sequence.name}_{scenario}_{name}.tum", times, chained[name])
            figure = plot_trajectories(reference, chained, f"{sequence.name}, {scenario}")
            figure.savefig(plots / f"{sequence.name}_{scenario}.png", dpi=100)
            if writer is not None:
                writer.add_figure(f"trajectory/{sequence.name}_{scenario}", figure)
            bar.update()
    bar.close()
    write_text_atomic(out_dir / "metrics.json", json.dumps(results, indent=2))
    return results


def format_metrics(results: dict) -> str:
    """A text table of ``metrics.json``: one row per (sequence, scenario, method)."""
    header = (
        f"{'sequence':8} {'scenario':10} {'method':14} {'ATE (m)':>8} {'RPE t (m)':>10} {'RPE r (deg)':>11} "
        f"{'GT-RPE t':>9} {'GT-RPE r':>9} {'drift %':>8}  {'sub-seq trans RMSE (m)':>24}  {'sub-seq rot RMSE (deg)':>24}"
    )
    lines = [header, "-" * len(header)]
    for sequence, by_scenario in results.items():
        for scenario, by_method in by_scenario.items():
            for method, m in by_method.items():
                trans = " ".join(f"{v:.4f}" for v in m["trans_rmse_m"])
                rot = " ".join(f"{v:.3f}" for v in m["rot_rmse_deg"])
                lines.append(
                    f"{sequence:8} {scenario:10} {method:14} {m['ate_rmse_m']:8.3f} {m['rpe_trans_m']:10.4f} "
                    f"{m['rpe_rot_deg']:11.3f} {m['gt_rpe_trans_m']:9.4f} {m['gt_rpe_rot_deg']:9.3f} "
                    f"{m['drift_pct']:8.1f}  {trans:>24}  {rot:>24}"
                )
    return "\n".join(lines)
