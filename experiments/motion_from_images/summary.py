"""The acceptance table of the motion study from duvio-eval runs: model vs the trivial answers.

Usage: python experiments/motion_from_images/summary.py SCENARIO EVAL_DIR [EVAL_DIR ...]
(one EVAL_DIR per seed). Prints, per sequence, ATE and translation RMSE per third of the model,
``vision_only``, ``mean_motion`` and ``zero_motion``, the model's gain over ``mean_motion``, and the
rotation between measured poses against ``imu_only`` (median over seeds, with the range); then,
per seed, the model's gain over ``mean_motion``, whether it beats both ``mean_motion`` and
``zero_motion`` in every third and on ATE (``all``) or on the whole sequence's translation RMSE and ATE
(``whole``), and its rotation over ``imu_only``'s.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from duvio.evaluation.metrics_file import load_metrics

METHODS = ("model", "vision_only", "inertial_only", "mean_motion", "zero_motion")


def main(scenario: str, runs: list[str]) -> None:
    seeds = [load_metrics(Path(r) / "metrics.json")[1] for r in runs]
    print("| seq | method | ATE (m) | trans RMSE per third (m) | gain over mean_motion (mean of thirds) | GT-RPE rot (deg) |")
    print("|---|---|---|---|---|---|")
    for sequence in seeds[0]:
        for method in (*METHODS, "imu_only"):
            per_seed = [s[sequence][scenario][method] for s in seeds]
            ate = [m["ate_rmse_m"] for m in per_seed]
            thirds = np.array([m["trans_rmse_m"] for m in per_seed])
            rot = [m["gt_rpe_rot_deg"] for m in per_seed]
            base = np.array([s[sequence][scenario]["mean_motion"]["trans_rmse_m"] for s in seeds])
            gain = (1 - thirds / base).mean(axis=1) * 100
            spread = lambda v: f"{np.median(v):.3f}" + (f" ({min(v):.3f}-{max(v):.3f})" if len(v) > 1 else "")
            cells = " / ".join(f"{np.median(thirds[:, k]):.4f}" for k in range(thirds.shape[1]))
            gain_cell = spread(list(gain)).replace("(", "(").rstrip() + " %" if method in ("model", "vision_only", "inertial_only") else ""
            print(f"| {sequence} | {method} | {spread(ate)} | {cells} | {gain_cell} | {spread(rot)} |")
    print()
    print("| sequence | " + " | ".join(f"seed {Path(r).name}" for r in runs) + " |")
    print("|---|" + "---|" * len(runs))
    for sequence in seeds[0]:
        print(f"| {sequence} | " + " | ".join(_verdict(s[sequence][scenario]) for s in seeds) + " |")


def whole_rmse(thirds: list[float]) -> float:
    """The whole sequence's translation RMSE from its thirds' (which differ in length by at most one frame)."""
    return float(np.sqrt(np.mean(np.square(thirds))))


def _verdict(methods: dict) -> str:
    """``gain %, all|whole|no, rot ratio`` of one seed on one sequence."""
    model = methods["model"]
    thirds = np.array(model["trans_rmse_m"])
    gain = (1 - thirds / np.array(methods["mean_motion"]["trans_rmse_m"])).mean() * 100
    baselines = [methods[b] for b in ("mean_motion", "zero_motion")]
    on_ate = all(model["ate_rmse_m"] < b["ate_rmse_m"] for b in baselines)
    every_third = on_ate and all((thirds < np.array(b["trans_rmse_m"])).all() for b in baselines)
    whole = on_ate and all(whole_rmse(thirds) < whole_rmse(b["trans_rmse_m"]) for b in baselines)
    rotation = model["gt_rpe_rot_deg"] / methods["imu_only"]["gt_rpe_rot_deg"]
    return f"{gain:.0f} %, {'all' if every_third else 'whole' if whole else 'no'}, rot {rotation:.2f}"


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2:])
