"""Pictures of a run: the scenario preview grid, the dehazer's restorations, trajectory plots."""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np
import torch
import torchvision
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from omegaconf import OmegaConf
from torch import Tensor, nn

from duvio.config import WaterConfig
from duvio.data.transforms import seeded
from duvio.scenarios import build_scenario


TURBID_TERMS = {
    "forward scatter": {"forward_scatter": [0.0, 0.0]},
    "marine snow": {"snow_brightness": [0.0, 0.0]},
    "low light": {"light": [1.0, 1.0], "read_std": 0.0, "shot_std": 0.0, "max_gain": 1.0},
}
"""The ``turbid`` scenario's terms beyond the medium, and the ``water`` values that turn each off."""


def turbid_term_columns(severity: float | None = None, water: WaterConfig | None = None) -> list[tuple[str, nn.Module]]:
    """The ``turbid`` scenario built up term by term: the medium alone, then each of :data:`TURBID_TERMS` added."""
    base = OmegaConf.structured(WaterConfig() if water is None else water)
    columns = []
    for k in range(len(TURBID_TERMS) + 1):
        off = list(TURBID_TERMS.values())[k:]
        label = "turbid: medium" if k == 0 else f"+ {list(TURBID_TERMS)[k - 1]}"
        columns.append((label, build_scenario("turbid", severity, OmegaConf.merge(base, *off))))
    return columns


def scenario_grid(
    window: Tensor,
    names: Sequence[str] = ("original", "distortion", "turbid"),
    severity: float | None = None,
    seed: int = 0,
    frames_shown: int = 3,
    water: WaterConfig | None = None,
    turbid_terms: bool = False,
) -> Tensor:
    """Side-by-side view of scenarios on one window, with a header naming each column.

    Args:
        window: (T, 1, H, W) float frames in [0, 1].
        names: one column per scenario (``original`` is labelled ``clean``).
        severity: for every scenario (``None``: defaults).
        seed: seeds every column alike.
        frames_shown: rows: frames picked evenly from the window.
        water: the ``turbid`` scenario's ranges (``None``: the defaults).
        turbid_terms: show ``turbid`` term by term (:func:`turbid_term_columns`) instead of one column.

    Returns:
        (1, 24 + rows * H, columns * W) float image in [0, 1].
    """
    height, width = window.shape[-2:]
    picks = sorted({int(round(t)) for t in np.linspace(0, window.shape[0] - 1, frames_shown)})
    shown: list[tuple[str, nn.Module]] = []
    for name in names:
        if name == "turbid" and turbid_terms:
            shown += turbid_term_columns(severity, water)
        else:
            shown.append(("clean" if name == "original" else name, build_scenario(name, severity, water)))
    columns = []
    for _, scenario in shown:
        degraded = seeded(scenario, window[None].float(), seed)[0]
        columns.append(torch.cat([degraded[t] for t in picks], dim=1))
    header = np.zeros((24, width * len(shown)), np.uint8)
    for k, (label, _) in enumerate(shown):
        cv2.putText(header, label, (k * width + 8, 17), cv2.FONT_HERSHEY_SIMPLEX, 0.55, 255, 1, cv2.LINE_AA)
    top = torch.from_numpy(header).float().div(255.0)[None].to(window.device)
    return torch.cat([top, torch.cat(columns, dim=2)], dim=1)


def restoration_grid(columns: Sequence[Tensor], shown: int = 4) -> Tensor:
    """Rows of images side by side (e.g. degraded | dehazed | clean) for the first ``shown`` frames.

    Shape:
        - Inputs: each (N, 1, H, W) in [0, 1].
        - Output: (1, rows, len(columns) * W + padding) on the CPU.
    """
    rows = torch.cat([c[:shown].float().clamp(0, 1).cpu() for c in columns], dim=3)
    return torchvision.utils.make_grid(rows, nrow=1, padding=2)


def _top_view(axes, reference: np.ndarray, estimates: dict[str, np.ndarray]) -> None:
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


def position_errors(reference: np.ndarray, estimate: np.ndarray) -> np.ndarray:
    """(N,) distance (m) between the positions of (N, 4, 4) poses at the same times."""
    return np.linalg.norm(estimate[:, :3, 3] - reference[:, :3, 3], axis=1)


def plot_trajectories(reference: np.ndarray, aligned: dict[str, np.ndarray], title: str, coloured: str | None = None) -> Figure:
    """Top views (x, y), scaled to the reference: left, the reference and the aligned estimates; right, the
    ``coloured`` estimate's path (default: the first) coloured by its position error (evo's ``-p``).

    Args:
        reference: (N, 4, 4) ground-truth poses.
        aligned: name -> (N, 4, 4) estimates at the same times, already aligned to the reference.
        title: of the figure.
        coloured: the estimate whose error colours the right view.
    """
    figure = Figure(figsize=(11, 5))
    left, right = figure.subplots(1, 2)
    _top_view(left, reference, aligned)
    left.set_title("aligned estimates")
    left.legend(loc="best", fontsize=8)
    name = coloured or next(iter(aligned))
    errors = position_errors(reference, aligned[name])
    points = aligned[name][:, :2, 3]
    path = LineCollection(np.stack([points[:-1], points[1:]], axis=1), cmap="viridis", linewidths=2)
    path.set_array((errors[:-1] + errors[1:]) / 2)  # each segment: the mean of its ends' errors
    _top_view(right, reference, {})
    right.lines[0].set(lw=1, ls="--", color="0.5")
    right.add_collection(path)
    right.set_title(f"{name}: position error")
    figure.colorbar(path, ax=right, label="position error (m)")
    figure.suptitle(title)
    figure.tight_layout()
    return figure


def grouped_bars(rows: list[dict], metric: str, label: str) -> Figure:
    """Bars of ``metric``'s mean (error bars: standard deviation over seeds) per configuration, grouped
    by (sequence, scenario), as :func:`duvio.evaluation.sweep.summarise` rows give them."""
    cases = sorted({(r["sequence"], r["scenario"]) for r in rows})
    groups = sorted({r["group"] for r in rows})
    by_key = {(r["group"], r["sequence"], r["scenario"]): r[metric] for r in rows}
    figure = Figure(figsize=(max(6.0, 1.2 * len(cases) * max(1, len(groups)) / 2), 4.0))
    axes = figure.subplots()
    width = 0.8 / max(1, len(groups))
    for k, group in enumerate(groups):
        stats = [by_key.get((group, *case)) for case in cases]
        x = np.arange(len(cases)) + (k - (len(groups) - 1) / 2) * width
        axes.bar(x, [s["mean"] if s and np.isfinite(s["mean"]) else np.nan for s in stats], width, yerr=[s["std"] if s else 0.0 for s in stats],
                 capsize=3, label=group)
    axes.set_xticks(np.arange(len(cases)), [f"{seq}\n{scen}" for seq, scen in cases])
    axes.set_ylabel(label)
    axes.legend(fontsize=7)
    figure.tight_layout()
    return figure
