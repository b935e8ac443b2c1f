"""Trajectory metrics: the paper's sub-sequence RMSE, and the field's ATE, RPE and drift (as evo computes them)."""

from __future__ import annotations

import numpy as np

from duvio import geometry
from duvio.geometry import ROTATION, TRANSLATION

SUBSEQUENCES = 3
"""The paper cuts each test sequence into three equal parts."""


def subsequence_rmse(estimate: np.ndarray, reference: np.ndarray, parts: int = SUBSEQUENCES) -> tuple[list[float], list[float]]:
    """RMSE of the relative translation (m) and rotation (deg) vectors, per equal part of the sequence.

    Args:
        estimate: (N, 6) relative poses, :data:`duvio.geometry.POSE_VECTOR_NAMES` order.
        reference: (N, 6) ground-truth relative poses.
        parts: number of consecutive parts.

    Returns:
        ``parts`` translation RMSEs and ``parts`` rotation RMSEs.
    """
    error = estimate - reference
    translation, rotation = [], []
    for chunk in np.array_split(error, parts):
        translation.append(float(np.sqrt(np.mean(np.sum(chunk[:, TRANSLATION] ** 2, axis=1)))))
        rotation.append(float(np.degrees(np.sqrt(np.mean(np.sum(chunk[:, ROTATION] ** 2, axis=1))))))
    return translation, rotation


ALIGNMENTS = ("se3", "sim3", "none")
"""How an estimate is aligned to the reference: rigid (stereo, VIO), with scale (monocular), or not."""


def umeyama_alignment(source: np.ndarray, target: np.ndarray, with_scale: bool = False) -> tuple[np.ndarray, np.ndarray, float]:
    """Least-squares alignment of (N, 3) ``source`` onto ``target`` (Umeyama 1991): SE(3), or Sim(3).

    Returns:
        rotation (3, 3), translation (3,) and scale (1 without ``with_scale``) with
        ``target ~ scale * rotation @ source + translation``.
    """
    mu_s, mu_t = source.mean(0), target.mean(0)
    covariance = (target - mu_t).T @ (source - mu_s) / len(source)
    u, singular, vt = np.linalg.svd(covariance)
    sign = np.eye(3)
    sign[2, 2] = np.sign(np.linalg.det(u @ vt)) or 1.0
    rotation = u @ sign @ vt
    variance = np.mean(np.sum((source - mu_s) ** 2, axis=1))
    scale = float(np.trace(np.diag(singular) @ sign) / variance) if with_scale else 1.0
    return rotation, mu_t - scale * rotation @ mu_s, scale


def align(estimate: np.ndarray, reference: np.ndarray, mode: str = "se3") -> np.ndarray:
    """The (N, 4, 4) estimate moved (and with ``sim3`` scaled) onto the reference's positions."""
    if mode not in ALIGNMENTS:
        raise ValueError(f"unknown alignment {mode!r}; known: {ALIGNMENTS}")
    if mode == "none":
        return estimate
    rotation, translation, scale = umeyama_alignment(estimate[:, :3, 3], reference[:, :3, 3], with_scale=mode == "sim3")
    aligned = estimate.copy()
    aligned[:, :3, :3] = rotation @ estimate[:, :3, :3]
    aligned[:, :3, 3] = scale * estimate[:, :3, 3] @ rotation.T + translation
    return aligned


def ate_rmse(estimate: np.ndarray, reference: np.ndarray, alignment: str = "se3") -> float:
    """Absolute trajectory error (m) of (N, 4, 4) poses after alignment (:data:`ALIGNMENTS`)."""
    aligned = align(estimate, reference, alignment)[:, :3, 3]
    return float(np.sqrt(np.mean(np.sum((aligned - reference[:, :3, 3]) ** 2, axis=1))))


def relative_pose_error(estimate: np.ndarray, reference: np.ndarray, starts: np.ndarray, ends: np.ndarray) -> tuple[float, float]:
    """RMSE of the translation (m) and rotation angle (deg) errors of the motions ``starts[k] -> ends[k]``.

    Args:
        estimate: (N, 4, 4) estimated poses.
        reference: (N, 4, 4) reference poses.
        starts: (K,) frame indices where each motion starts.
        ends: (K,) frame indices where each motion ends.
    """
    est = geometry.relative_pose(estimate[starts], estimate[ends])
    ref = geometry.relative_pose(reference[starts], reference[ends])
    error = geometry.relative_pose(ref, est)
    translation = np.sqrt(np.mean(np.sum(error[:, :3, 3] ** 2, axis=1)))
    rotation = np.degrees(np.sqrt(np.mean(geometry.rotation_angle(error[:, :3, :3]) ** 2)))
    return float(translation), float(rotation)


def rpe(estimate: np.ndarray, reference: np.ndarray, delta: int = 1) -> tuple[float, float]:
    """Relative pose error over ``delta`` frames: RMSE of translation (m) and rotation angle (deg)."""
    frames = np.arange(len(reference) - delta)
    return relative_pose_error(estimate, reference, frames, frames + delta)


DELTA_UNITS = ("f", "m", "s")
"""Units of an RPE delta: frames (poses of the trajectory), metres of the reference's path, seconds."""


def delta_pairs(reference: np.ndarray, times_s: np.ndarray, delta: float, unit: str = "f") -> tuple[np.ndarray, np.ndarray]:
    """Consecutive motions of at least ``delta`` :data:`DELTA_UNITS`, each starting where the last ended
    (evo's ``--delta``/``--delta_unit`` without ``--all_pairs``, paths taken along the reference as
    evo's ``--pairs_from_reference``).

    Args:
        reference: (N, 4, 4) reference poses.
        times_s: (N,) their times (s).
        delta: the motion's length, > 0 (a whole number of frames for ``f``).
        unit: ``f``, ``m`` or ``s``.

    Returns:
        (K,) start and (K,) end indices.

    Raises:
        ValueError: an unknown unit, a delta that is not positive, or one longer than the trajectory.
    """
    if unit not in DELTA_UNITS:
        raise ValueError(f"delta unit {unit!r}: expected one of {', '.join(DELTA_UNITS)}")
    if not delta > 0 or (unit == "f" and delta != int(delta)):
        raise ValueError(f"delta {delta} {unit}: expected a positive {'whole number' if unit == 'f' else 'number'}")
    if unit == "f":
        ids = np.arange(0, len(reference), int(delta))
    else:
        steps = np.linalg.norm(np.diff(reference[:, :3, 3], axis=0), axis=1) if unit == "m" else np.diff(times_s)
        ids, travelled = [0], 0.0
        for end, step in enumerate(steps, start=1):
            travelled += float(step)
            if travelled >= delta * (1 - 1e-9):  # a whole number of frame intervals in seconds despite rounding
                ids.append(end)
                travelled = 0.0
        ids = np.array(ids)
    if len(ids) < 2:
        raise ValueError(f"a delta of {delta:g} {unit} is longer than the trajectory: no motion to compare")
    return ids[:-1], ids[1:]


def groundtruth_rpe(estimate: np.ndarray, reference: np.ndarray, groundtruth_frames: np.ndarray) -> tuple[float, float]:
    """Relative pose error between consecutive ground-truth frames (the measured poses only).

    AQUALOC measures every 5th frame; the per-frame reference between them is interpolated, and this
    metric leaves the interpolation out.

    Args:
        estimate: (N, 4, 4) estimated poses.
        reference: (N, 4, 4) reference poses.
        groundtruth_frames: increasing indices of the frames with a measured pose (at least two).
    """
    frames = np.asarray(groundtruth_frames)
    if len(frames) < 2:
        raise ValueError("groundtruth_rpe needs at least two ground-truth frames")
    return relative_pose_error(estimate, reference, frames[:-1], frames[1:])


def drift_pct(estimate: np.ndarray, reference: np.ndarray) -> float:
    """End-point position error as a percentage of the reference path length."""
    length = geometry.path_length(reference)
    end_error = np.linalg.norm(estimate[-1, :3, 3] - reference[-1, :3, 3])
    return float(100.0 * end_error / length) if length > 0 else float("nan")


def pose_metrics(
    estimate: np.ndarray,
    reference: np.ndarray,
    groundtruth_frames: np.ndarray | None = None,
    alignment: str = "se3",
    rpe_motions: tuple[np.ndarray, np.ndarray] | None = None,
) -> dict:
    """Every metric of (N, 4, 4) estimated poses against the (N, 4, 4) reference at the same times.

    With ``se3`` (or ``none``) only the ATE is taken after alignment: the relative metrics do not
    change under a rigid motion, and the drift is the end-point error of the estimate as it is.
    With ``sim3`` the estimate is aligned and scaled first, and every metric is of the result.
    ``groundtruth_frames`` (the frames with a measured pose; default: all) gives
    ``gt_rpe_trans_m`` and ``gt_rpe_rot_deg``. ``rpe_motions`` (start and end indices, see
    :func:`delta_pairs`; default: every frame to the next) gives ``rpe_trans_m`` and ``rpe_rot_deg``.
    """
    if alignment == "sim3":
        estimate, alignment = align(estimate, reference, "sim3"), "none"
    relative = geometry.pose_to_vector(geometry.consecutive_relative_poses(estimate))
    reference_relative = geometry.pose_to_vector(geometry.consecutive_relative_poses(reference))
    translation, rotation = subsequence_rmse(relative, reference_relative)
    rpe_t, rpe_r = relative_pose_error(estimate, reference, *rpe_motions) if rpe_motions else rpe(estimate, reference)
    if groundtruth_frames is None:
        groundtruth_frames = np.arange(len(reference))
    gt_rpe_t, gt_rpe_r = groundtruth_rpe(estimate, reference, groundtruth_frames)
    return {
        "trans_rmse_m": translation,
        "rot_rmse_deg": rotation,
        "ate_rmse_m": ate_rmse(estimate, reference, alignment),
        "rpe_trans_m": rpe_t,
        "rpe_rot_deg": rpe_r,
        "gt_rpe_trans_m": gt_rpe_t,
        "gt_rpe_rot_deg": gt_rpe_r,
        "drift_pct": drift_pct(estimate, reference),
    }


def trajectory_metrics(relative: np.ndarray, reference_poses: np.ndarray, groundtruth_frames: np.ndarray | None = None) -> dict:
    """:func:`pose_metrics` of an estimate given as (N-1, 6) relative poses, chained from the first reference pose."""
    estimate = geometry.chain(reference_poses[0], geometry.vector_to_pose(relative))
    return pose_metrics(estimate, reference_poses, groundtruth_frames)
