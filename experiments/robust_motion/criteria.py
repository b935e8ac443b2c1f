"""Issue 25's criteria from duvio-eval runs, per seed: the model against the trivial answers, the survey
prior and its own ablations.

Usage: python experiments/robust_motion/criteria.py RUN [RUN ...] (one per seed; each a duvio-eval run
dir, or its ``metrics.json`` under any name, such as the files in ``results/``; evaluated over
``original``, and ``turbid`` where it was). Per sequence and seed it
prints the model's translation RMSE (mean of thirds) over ``zero_motion``'s, ``mean_motion``'s and the
``survey_prior``'s, its ATE over the best of them, its RMSE over the better of ``vision_only`` and
``inertial_only`` (fusion), its rotation between measured poses over ``imu_only``'s, and ``turbid``'s
RMSE over ``original``'s; then which criteria hold for every seed; then the errors themselves
(translation RMSE, mean of thirds, and ATE) of the model, its ablations and the trivial answers.

``criteria.py --summary NAME=RUN[,RUN ...] [NAME=RUN ...]`` instead prints one table row per model (the
runs after its name are its evaluations on different sequences): on how many of their sequences it
beats every trivial answer and meets the fusion bar, its worst fusion ratio, and the sequences where it
does not beat them.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from duvio.evaluation.metrics_file import load_metrics

TRIVIAL = ("zero_motion", "mean_motion", "survey_prior")
SURVEYS = ("h01", "h07")
"""Where the model must be at most :data:`SURVEY_BAR` times the survey prior in every third."""
SURVEY_BAR, FUSION_BAR, ROTATION_BAR = 0.75, 1.05, 1.05


def mean_of_thirds(method: dict) -> float:
    return float(np.mean(method["trans_rmse_m"]))


def ratios(sequence: str, scenarios: dict) -> dict[str, float]:
    """The ratios of one seed on one sequence (below 1: the model is better)."""
    methods = scenarios["original"]
    model = methods["model"]
    row = {name: mean_of_thirds(model) / mean_of_thirds(methods[name]) for name in TRIVIAL if name in methods}
    row["ate"] = model["ate_rmse_m"] / min(methods[name]["ate_rmse_m"] for name in TRIVIAL if name in methods)
    if sequence in SURVEYS and "survey_prior" in methods:
        row["worst_third_vs_survey"] = float(np.max(np.array(model["trans_rmse_m"]) / np.array(methods["survey_prior"]["trans_rmse_m"])))
    row["fusion"] = mean_of_thirds(model) / min(mean_of_thirds(methods[name]) for name in ("vision_only", "inertial_only"))
    row["rotation"] = model["gt_rpe_rot_deg"] / methods["imu_only"]["gt_rpe_rot_deg"]
    if "turbid" in scenarios:
        row["turbid"] = mean_of_thirds(scenarios["turbid"]["model"]) / mean_of_thirds(model)
    return row


def holds(row: dict[str, float]) -> dict[str, bool]:
    """Which criteria one seed meets on one sequence."""
    verdict = {"beats trivial": all(row[name] < 1 for name in (*TRIVIAL, "ate") if name in row),
               "fusion": row["fusion"] <= FUSION_BAR, "rotation": row["rotation"] <= ROTATION_BAR}
    if "worst_third_vs_survey" in row:
        verdict["surveys"] = row["worst_third_vs_survey"] <= SURVEY_BAR
    if "turbid" in row:
        verdict["turbid hurts"] = row["turbid"] > 1
    return verdict


def metrics_path(run: str) -> Path:
    """A run dir's ``metrics.json``, or the file itself."""
    return Path(run) / "metrics.json" if Path(run).is_dir() else Path(run)


def run_name(run: str) -> str:
    """What the tables call a run: its dir's name, or its file's name without ``.json``."""
    return Path(run).name if Path(run).is_dir() else Path(run).stem


SUMMARY_HEADER = ("| run | beats every trivial answer | fusion <= 1.05 | worst fusion | does not beat them on |\n"
                  "|---|---|---|---|---|")


def summary_row(name: str, runs: list[str]) -> str:
    """One model's row over the sequences of ``runs`` (evaluations of one checkpoint); a sequence in two
    of them is refused, since it would count twice."""
    sequences: dict[str, dict] = {}
    for run in runs:
        for sequence, scenarios in load_metrics(metrics_path(run))[1].items():
            if sequence in sequences:
                raise SystemExit(f"criteria.py: {sequence} is in more than one of {', '.join(runs)}")
            sequences[sequence] = scenarios
    rows = {sequence: ratios(sequence, scenarios) for sequence, scenarios in sequences.items()}
    verdicts = {sequence: holds(row) for sequence, row in rows.items()}
    worst = max(rows, key=lambda sequence: rows[sequence]["fusion"])
    lost = [sequence for sequence, verdict in verdicts.items() if not verdict["beats trivial"]]
    beats = len(rows) - len(lost)
    fusion = sum(verdict["fusion"] for verdict in verdicts.values())
    return (f"| {name} | {beats} / {len(rows)} | {fusion} / {len(rows)} | {rows[worst]['fusion']:.3f} ({worst}) | "
            f"{', '.join(lost) or '-'} |")


def main(runs: list[str]) -> None:
    seeds = [load_metrics(metrics_path(r))[1] for r in runs]
    others = [run for run, seed in zip(runs, seeds) if set(seed) != set(seeds[0])]
    if others:
        raise SystemExit(f"criteria.py: {', '.join(others)} evaluated other sequences than {runs[0]}: a table compares "
                         "seeds on the same sequences (--summary joins one model's evaluations on different ones)")
    columns = ("zero_motion", "mean_motion", "survey_prior", "ate", "worst_third_vs_survey", "fusion", "rotation", "turbid")
    print("| seq | run | " + " | ".join(columns) + " |")
    print("|---|---|" + "---|" * len(columns))
    met: dict[str, list[bool]] = {}
    for sequence in seeds[0]:
        for run, seed in zip(runs, seeds):
            row = ratios(sequence, seed[sequence])
            print(f"| {sequence} | {run_name(run)} | " + " | ".join(f"{row[c]:.3f}" if c in row else "" for c in columns) + " |")
            for name, ok in holds(row).items():
                met.setdefault(name, []).append(ok)
    print()
    for name, oks in met.items():
        print(f"- {name}: {sum(oks)} of {len(oks)} (sequence, seed) pairs")
    methods = ("model", "vision_only", "inertial_only", *TRIVIAL)
    print()
    print("| run | seq | " + " | ".join(f"{m} RMSE / ATE" for m in methods) + " |")
    print("|---|---|" + "---|" * len(methods))
    for sequence in seeds[0]:
        for run, seed in zip(runs, seeds):
            found = seed[sequence]["original"]
            cells = [f"{mean_of_thirds(found[m]):.4f} / {found[m]['ate_rmse_m']:.3f}" if m in found else "" for m in methods]
            print(f"| {run_name(run)} | {sequence} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--summary", action="store_true", help="one row per NAME=RUN[,RUN ...]: a model's evaluations")
    parser.add_argument("runs", nargs="+", metavar="RUN")
    args = parser.parse_args()
    if args.summary:
        print(SUMMARY_HEADER)
        for model in args.runs:
            name, separator, runs = model.partition("=")
            if not separator:
                parser.error(f"--summary takes NAME=RUN[,RUN ...], not {model}")
            print(summary_row(name, runs.split(",")))
    else:
        main(args.runs)
