"""Scoring an estimated trajectory of any system against a sequence's ground truth (``duvio-score``).

The estimate is associated with the reference by timestamp (nearest, within a tolerance), then
scored with :func:`duvio.evaluation.metrics.pose_metrics`, the code ``duvio-eval`` uses: so an
``_est.tum`` of ``duvio-eval`` scores exactly as ``duvio-eval`` reported it.
"""

from __future__ import annotations

import logging
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from duvio import geometry
from duvio.data import aqualoc
from duvio.data.aqualoc import AqualocSource
from duvio.data.euroc import EurocSource
from duvio.data.records import Calibration
from duvio.data.sync import read_synchronized
from duvio.data.trajectory_files import read_tum
from duvio.errors import DataFormatError
from duvio.evaluation.metrics import align, delta_pairs, pose_metrics
from duvio.visualization import plot_trajectories

log = logging.getLogger(__name__)

MAX_DIFF_S = 0.01
"""Largest time difference of an associated pair (evo's default)."""


@dataclass(frozen=True)
class Reference:
    """Ground truth to score against: (N,) times (s), (N, 4, 4) camera poses, (N,) measured (not
    interpolated), and the calibration where it came from a dataset (for body-frame estimates)."""

    name: str
    times_s: np.ndarray
    poses: np.ndarray
    measured: np.ndarray
    calibration: Calibration | None = None


def reference_from_dataset(root: str | os.PathLike, number: int | None, site: str = "harbor") -> Reference:
    """A sequence's ground truth on every kept frame, as ``duvio-eval`` writes it: of an AQUALOC folder
    (camera clock), or of a EuRoC ASL folder (a ``mav0`` folder, its parent, or a folder of recordings;
    one clock)."""
    root = Path(root)
    euroc_root = root.parent if root.name == "mav0" else root
    if (euroc_root / "mav0").is_dir() or any((p / "mav0").is_dir() for p in euroc_root.iterdir()):
        source = EurocSource(euroc_root)
    else:
        source = AqualocSource(root, aqualoc.get_site(site).name)
    if number is None:
        available = source.available()
        if not available:
            raise DataFormatError(f"{root}: no sequences found (an AQUALOC or EuRoC ASL folder?)")
        if len(available) > 1:
            raise ValueError(f"{root} holds sequences {available}: give the sequence number (--sequence N)")
        number = available[0]
    sequence = read_synchronized(source, number, check_files=False)
    return Reference(sequence.name, sequence.timestamps_ns / 1e9, sequence.poses, sequence.has_groundtruth, sequence.calibration)


def body_to_camera(poses: np.ndarray, calibration: Calibration) -> np.ndarray:
    """(N, 4, 4) body (IMU) poses -> the camera's: ``T_wc = T_wb T_bc``."""
    return poses @ geometry.invert_pose(calibration.T_cam_imu)


def reference_from_tum(path: str | os.PathLike) -> Reference:
    """A TUM file of ground truth; every pose counts as measured."""
    times, poses = read_tum(Path(path))
    return Reference(Path(path).stem, times, poses, np.ones(len(times), dtype=bool))


def associate(times_s: np.ndarray, reference_s: np.ndarray, max_diff_s: float = MAX_DIFF_S) -> tuple[np.ndarray, np.ndarray]:
    """Pairs ``(estimate index, reference index)``: each reference time with its nearest estimate time
    within ``max_diff_s``, one reference time per estimate (the closest)."""
    right = np.clip(np.searchsorted(times_s, reference_s), 1, len(times_s) - 1)
    nearest = np.where(np.abs(times_s[right - 1] - reference_s) <= np.abs(times_s[right] - reference_s), right - 1, right)
    gap = np.abs(times_s[nearest] - reference_s)
    order = np.lexsort((gap, nearest))  # by estimate index, closest first
    first = order[np.r_[True, np.diff(nearest[order]) != 0]]
    keep = np.sort(first[gap[first] <= max_diff_s])
    return nearest[keep], keep


def associated_poses(
    times_s: np.ndarray, poses: np.ndarray, reference: Reference, alignment: str = "se3", max_diff_s: float = MAX_DIFF_S
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The (M, 4, 4) estimated and reference poses at the M associated times, and the reference's indices.

    With ``se3`` the estimate is anchored at the reference's first associated pose (as ``duvio-eval``
    chains its estimates), so that the drift means something for a system that starts in its own frame.

    Raises:
        DataFormatError: fewer than two poses associate.
    """
    interval = float(np.median(np.diff(reference.times_s)))
    if max_diff_s >= interval / 2:
        log.warning(f"max-diff {max_diff_s} s is half the ground truth's frame interval ({interval:.4f} s) or more: "
                    "a pose can pair with a neighbouring frame's estimate")
    mine, theirs = associate(times_s, reference.times_s, max_diff_s)
    if len(mine) < 2:
        raise DataFormatError(
            f"the estimate ({times_s[0]:.3f} to {times_s[-1]:.3f} s) and the ground truth {reference.name} "
            f"({reference.times_s[0]:.3f} to {reference.times_s[-1]:.3f} s) share {len(mine)} poses within "
            f"{max_diff_s} s: are both on the same clock (seconds)?"
        )
    estimate, truth = poses[mine], reference.poses[theirs]
    if alignment == "se3":
        estimate = truth[0] @ geometry.invert_pose(estimate[0]) @ estimate
    return estimate, truth, theirs


def score(
    times_s: np.ndarray,
    poses: np.ndarray,
    reference: Reference,
    alignment: str = "se3",
    max_diff_s: float = MAX_DIFF_S,
    delta: float = 1,
    delta_unit: str = "f",
) -> tuple[dict, int]:
    """Metrics of an estimate against ``reference``, and the number of associated poses.

    Every metric is taken over the associated poses only (:func:`associated_poses`), so a sparse
    (keyframe) estimate is scored over the span and the motions it has. The RPE is over ``delta``
    associated poses, metres or seconds (:func:`duvio.evaluation.metrics.delta_pairs`), recorded as
    ``rpe_delta`` and ``rpe_delta_unit``. ``gt_rpe_*`` are NaN when fewer than two measured poses are
    associated.

    Raises:
        DataFormatError: fewer than two poses associate.
        ValueError: a delta unit or length that gives no motion.
    """
    estimate, truth, theirs = associated_poses(times_s, poses, reference, alignment, max_diff_s)
    measured = np.flatnonzero(reference.measured[theirs])
    motions = delta_pairs(truth, reference.times_s[theirs], delta, delta_unit)
    metrics = pose_metrics(estimate, truth, measured if len(measured) >= 2 else None, alignment, motions)
    if len(measured) < 2:
        metrics["gt_rpe_trans_m"] = metrics["gt_rpe_rot_deg"] = float("nan")
    return {**metrics, "rpe_delta": delta, "rpe_delta_unit": delta_unit}, len(theirs)


def score_figure(
    times_s: np.ndarray, poses: np.ndarray, reference: Reference, name: str, alignment: str = "se3", max_diff_s: float = MAX_DIFF_S
) -> Figure:
    """:func:`duvio.visualization.plot_trajectories` of the associated, aligned estimate over the reference."""
    estimate, truth, _ = associated_poses(times_s, poses, reference, alignment, max_diff_s)
    return plot_trajectories(truth, {name: align(estimate, truth, alignment)}, f"{name} against {reference.name} ({alignment} alignment)")
