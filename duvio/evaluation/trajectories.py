"""Whole-sequence evaluation: the network with its LSTM state carried across windows, and baselines.

For every (test sequence, scenario) it writes TUM trajectories (evo-readable, the estimate starting
at the first ground-truth pose), a trajectory plot, and the metrics of :mod:`duvio.evaluation.metrics` for the
model and each baseline:

* the trivial answers of :mod:`duvio.evaluation.baselines`: ``zero_motion``, ``mean_motion`` (the
  training split's mean translation, recorded in the checkpoint, with the gyro's rotation),
  ``imu_only`` and ``survey_prior`` (the mean over the dataset's training surveys, h02/h04/h06 by
  default; absent where the dataset holds no training sequence);
* ``vision_only`` / ``inertial_only``: the network with the other modality's features masked.
"""

from __future__ import annotations

from collections.abc import Callable
from contextlib import nullcontext
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import default_collate
from tqdm import tqdm

from duvio import geometry
from duvio.config import EvalConfig, ScenarioConfig
from duvio.data.datamodule import PoseDataModule
from duvio.data.records import open_source
from duvio.data.trajectory_files import write_tum
from duvio.data.windows import inverse_motion, reversed_batch
from duvio.evaluation import baselines
from duvio.evaluation.metrics import align, trajectory_metrics
from duvio.evaluation.metrics_file import write_metrics
from duvio.hardware import resolve_device
from duvio.models.derotation import warn_if_other_camera
from duvio.tasks.pose import PoseTask
from duvio.visualization import plot_trajectories

NETWORK_RUNS = {"model": "both", "vision_only": "vision", "inertial_only": "inertial"}
BASELINES = (*baselines.POSE_BASELINES, "vision_only", "inertial_only")
"""What each model is compared with: the registered baselines, then the ablations."""


def _run_windows(
    task: PoseTask, module: PoseDataModule, items: list[int], device: torch.device, bf16: bool, carry_state: bool,
    runs: dict[str, str], backwards: bool, on_window: Callable[[], object],
) -> dict[str, list[np.ndarray]]:
    """The network over ``items`` in the order given, each window's (T-1, 6) motions per run; ``backwards``
    plays every prepared (degraded, dehazed) window backwards and returns the motions it implies for the
    forward pairs (inverted, in forward order). ``on_window`` is called after each window."""
    dataset = module.datasets["test"]
    states = dict.fromkeys(runs)
    outputs: dict[str, list[np.ndarray]] = {name: [] for name in runs}
    autocast = torch.autocast(device.type, dtype=torch.bfloat16) if bf16 else nullcontext()
    for item in items:
        batch = {k: v.to(device) if torch.is_tensor(v) else v for k, v in default_collate([dataset[item]]).items()}
        batch = module.prepare_batch(batch, "test")
        with autocast:
            frames = task.dehaze(batch["frames"])  # once for all runs
        imu, gyro_rotation = batch["imu"], batch["gyro_rotation"]
        if backwards:
            frames, imu, gyro_rotation = reversed_batch(frames, imu, gyro_rotation)
        with autocast:
            for name, modality in runs.items():
                state = states[name] if carry_state else None
                prediction, states[name] = task.net(frames, imu, state, modality, gyro_rotation)
                motion = prediction[0].float().cpu().numpy().astype(np.float64)
                outputs[name].append(inverse_motion(motion)[::-1] if backwards else motion)
        on_window()
    return outputs


@torch.no_grad()
def predict(
    task: PoseTask, module: PoseDataModule, sequence: int, device: torch.device, bf16: bool, carry_state: bool = True,
    runs: dict[str, str] = NETWORK_RUNS, time_symmetric: str = "off", on_window: Callable[[], object] = lambda: None,
) -> dict[str, np.ndarray]:
    """Runs the network over one test sequence, window after window, carrying the LSTM state
    (or starting every window afresh, as in training, without ``carry_state``).

    With ``time_symmetric`` the frames are also played backwards, each window reversed as
    :func:`~duvio.data.windows.reverse_in_time` does in training, and each frame pair's motion is the
    mean of the forward estimate and the inverse of the backward one (:func:`geometry.halfway_motion`):
    an error the network makes whichever way the frames run, such as a constant bias, cancels.
    ``sequence`` plays the whole sequence backwards, the last window first, carrying the state as the
    forward pass does (offline); ``window`` plays each window backwards on its own from a zero state,
    so a window's motions are known once its last frame is in (causal, one window's latency).
    ``on_window`` is called after each window the network runs (a progress bar's ``update``).

    Returns:
        (N-1, 6) relative poses for each of ``runs`` (name: modality; default :data:`NETWORK_RUNS`).
    """
    items = [i for i, (s, _, _) in enumerate(module.datasets["test"].index) if s == sequence]
    forward = _run_windows(task, module, items, device, bf16, carry_state, runs, False, on_window)
    result = {name: np.concatenate(chunks) for name, chunks in forward.items()}
    if time_symmetric != "off":
        whole = time_symmetric == "sequence"
        backward = _run_windows(task, module, items[::-1] if whole else items, device, bf16, carry_state and whole, runs, True, on_window)
        for name, chunks in backward.items():
            result[name] = geometry.halfway_motion(result[name], np.concatenate(chunks[::-1] if whole else chunks))
    return result


def metric_tag(sequence: str, scenario: str, method: str, key: str) -> str:
    """The TensorBoard tag under which :func:`evaluate` writes one metric."""
    return f"test/{sequence}/{scenario}/{method}/{key}"


def scalar_metrics(metrics: dict) -> dict[str, float]:
    """One method's metrics as scalars: per-sub-sequence lists become their mean (``<key>_mean``)."""
    return {f"{k}_mean" if isinstance(v, list) else k: float(np.mean(v)) for k, v in metrics.items()}


def _write_sequence(out_dir: Path, sequence: str, scenario: str, relative: dict[str, np.ndarray], reference: np.ndarray,
                    measured: np.ndarray, times: np.ndarray, scores: dict, writer, step: int) -> None:
    """One (sequence, scenario)'s TUM trajectories, its plot, and its TensorBoard scalars and figure."""
    trajectories, name = out_dir / "trajectories", f"{sequence}_{scenario}"
    chained = {method: geometry.chain(reference[0], geometry.vector_to_pose(r)) for method, r in relative.items()}
    write_tum(trajectories / f"{name}_gt.tum", times, reference)
    write_tum(trajectories / f"{name}_gt_measured.tum", times[measured], reference[measured])
    write_tum(trajectories / f"{name}_est.tum", times, chained["model"])
    for method in BASELINES:
        if method in chained:
            write_tum(trajectories / f"{name}_{method}.tum", times, chained[method])
    aligned = {method: align(poses, reference) for method, poses in chained.items()}
    figure = plot_trajectories(reference, aligned, f"{sequence}, {scenario} (SE(3)-aligned)")
    figure.savefig(out_dir / "plots" / f"{name}.png", dpi=100)
    if writer is not None:
        writer.add_figure(f"trajectory/{name}", figure, step)
        for method, metrics in scores.items():
            for key, value in scalar_metrics(metrics).items():
                writer.add_scalar(metric_tag(sequence, scenario, method, key), value, step)


def evaluate(task: PoseTask, cfg: EvalConfig, out_dir: Path, writer=None, step: int = 0) -> dict:
    """Evaluates ``task`` on ``cfg.data.test_sequences`` under each of ``cfg.scenarios`` (with the
    severity, seed, device, bf16, progress, carry_state and time_symmetric of ``cfg``); writes into ``out_dir``.

    With a ``writer``, every metric of every method is also a TensorBoard scalar (:func:`metric_tag`)
    at ``step`` (the checkpoint's training step), and each trajectory plot a figure.

    Returns:
        ``{sequence: {scenario: {"model": metrics, baseline: metrics, ...}}}``, also in ``metrics.json``.
    """
    device = resolve_device(cfg.device)
    task = task.to(device).eval()
    statistics = baselines.training_statistics(task, cfg.data, open_source(cfg.data))
    results: dict = {}
    (out_dir / "plots").mkdir(parents=True, exist_ok=True)
    bar = tqdm(desc="evaluate", unit="window", disable=not cfg.progress)
    for scenario in cfg.scenarios:
        module = PoseDataModule.test_split(cfg.data, ScenarioConfig(test=scenario, severity=cfg.severity, seed=cfg.seed), cfg.progress,
                                           cfg.water)
        if bar.total is None:  # every scenario has the same windows
            bar.reset(total=len(module.datasets["test"]) * len(cfg.scenarios) * (1 if cfg.time_symmetric == "off" else 2))
        for index, sequence in enumerate(module.store.load(list(cfg.data.test_sequences))):
            bar.set_postfix_str(f"{sequence.name} {scenario}")
            if scenario == cfg.scenarios[0]:
                warn_if_other_camera(task.net, sequence.name, sequence.calibration)
            relative = predict(task, module, index, device, cfg.bf16, cfg.carry_state, time_symmetric=cfg.time_symmetric,
                               on_window=bar.update)
            relative.update(baselines.baseline_motions(sequence, statistics))
            reference, measured = sequence.poses, np.flatnonzero(sequence.has_groundtruth)
            scores = {name: trajectory_metrics(relative[name], reference, measured) for name in ("model", *BASELINES) if name in relative}
            results.setdefault(sequence.name, {})[scenario] = scores
            _write_sequence(out_dir, sequence.name, scenario, relative, reference, measured, sequence.timestamps_ns / 1e9,
                            scores, writer, step)
    bar.close()
    write_metrics(out_dir / "metrics.json", "pose", results)
    return results
