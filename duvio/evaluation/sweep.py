"""A Hydra multirun's runs (or any folder of Hydra runs), read back: what each run overrode, its
``metrics.json`` (of ``duvio-eval`` or ``duvio-eval-dehazer``), or why it has none; seeds grouped
into mean and spread (``duvio-report``)."""

from __future__ import annotations

import itertools
import math
import statistics
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import yaml

from duvio.errors import DataFormatError
from duvio.evaluation.metrics_file import load_metrics
from duvio.evaluation.report import read_metrics

METRICS = {"pose": ("ate_rmse_m", "trans_rmse_m", "rot_rmse_deg"), "dehazer": ("psnr", "ssim", "pair_corr")}
"""What the report tabulates for each kind of evaluation (per-third RMSEs are averaged over the thirds;
a dehazer evaluation written before ``pair_corr`` existed shows it as nan)."""
FRAMES = "test frames"
"""The "sequence" of a dehazer evaluation's rows (it scores frames of all test sequences together)."""
GROUPED_OUT = ("seed",)
"""Overrides that repeat a configuration rather than change it."""


@dataclass(frozen=True)
class Run:
    """One run: its folder, the overrides it ran with, and its metrics or the reason it has none.

    Attributes:
        number: the job number of a multirun's numbered folder; ``None`` for a named run folder.
        kind: ``pose`` or ``dehazer``; dehazer metrics are stored as ``{FRAMES: {scenario: {method: ...}}}``.
    """

    number: int | None
    path: Path
    overrides: dict[str, str]
    metrics: dict | None
    problem: str | None
    kind: str = "pose"

    def group(self, varied: set[str]) -> str:
        """A named run's folder name; a job's values of the ``varied`` overrides, those of
        :data:`GROUPED_OUT` left out (``all`` if none)."""
        if self.number is None:
            return self.path.name
        kept = [f"{k}={v}" for k, v in sorted(self.overrides.items()) if k in varied and k not in GROUPED_OUT]
        return " ".join(kept) or "all"


def varied_keys(runs: list[Run]) -> set[str]:
    """The overrides whose values differ between the runs (or that some runs lack)."""
    keys = {k for r in runs for k in r.overrides}
    return {k for k in keys if len({r.overrides.get(k) for r in runs}) > 1}


def read_overrides(path: Path) -> dict[str, str]:
    """{key: value} of a Hydra ``overrides.yaml`` (``+``/``~`` prefixes dropped)."""
    entries = yaml.safe_load(path.read_text()) or []
    return dict(str(e).lstrip("+~").split("=", 1) for e in entries if "=" in str(e))


def _last_line(paths: list[Path]) -> str:
    """The last non-empty line of the first of ``paths`` (a run's logs), or ``no log``."""
    lines = [line for line in paths[0].read_text(errors="replace").splitlines() if line.strip()] if paths else []
    return lines[-1].strip()[-200:] if lines else "no log"


def _dehazer_metrics(path: Path) -> dict | None:
    """A ``duvio-eval-dehazer`` metrics.json (``{scenario: {method: {psnr, ssim, ...}}}``) as rows of :data:`FRAMES`, else ``None``."""
    try:
        kind, content = load_metrics(path)
    except DataFormatError:
        return None
    return {FRAMES: content} if kind == "dehazer" else None


def read_run(number: int | None, path: Path) -> Run:
    """A run folder: ``.hydra/overrides.yaml`` and ``metrics.json`` (or the last line of its log)."""
    overrides = read_overrides(path / ".hydra" / "overrides.yaml")
    metrics_file = path / "metrics.json"
    if not metrics_file.is_file():
        return Run(number, path, overrides, None, f"no metrics.json (last log line: {_last_line(sorted(path.glob('*.log')))})")
    dehazer = _dehazer_metrics(metrics_file)
    if dehazer is not None:
        return Run(number, path, overrides, dehazer, None, "dehazer")
    try:
        return Run(number, path, overrides, read_metrics(metrics_file), None)
    except DataFormatError as err:
        return Run(number, path, overrides, None, str(err))


def _choices(value: str) -> int | None:
    """Values of one command-line override: top-level commas + 1 (``None`` for range() and the like)."""
    if "(" in value:
        return None
    depth = commas = 0
    for char in value:
        depth += (char in "[{") - (char in "]}")
        commas += char == "," and depth == 0
    return commas + 1


def expected_jobs(sweep_dir: Path) -> int | None:
    """How many jobs the sweep in ``multirun.yaml`` makes (``None`` when it cannot tell)."""
    config = sweep_dir / "multirun.yaml"
    if not config.is_file():
        return None
    task = ((yaml.safe_load(config.read_text()) or {}).get("hydra") or {}).get("overrides", {}).get("task") or []
    counts = [_choices(str(entry).split("=", 1)[1]) for entry in task if "=" in str(entry)]
    return None if None in counts else int(math.prod(counts))


def read_sweep(sweep_dir: str | Path) -> tuple[list[Run], list[int]]:
    """The runs in a folder and the job numbers missing.

    Runs are sub-folders with ``.hydra/``: a multirun's numbered jobs (each reported, with or without
    metrics) and named run folders that have a ``metrics.json`` (e.g. ``make demo``'s evaluations).
    """
    sweep_dir = Path(sweep_dir)
    if not sweep_dir.is_dir():
        raise FileNotFoundError(f"{sweep_dir}: no such sweep folder")
    hydra_runs = sorted(p for p in sweep_dir.iterdir() if p.is_dir() and (p / ".hydra").is_dir())
    folders = sorted((int(p.name), p) for p in hydra_runs if p.name.isdigit())
    named = [p for p in hydra_runs if not p.name.isdigit() and (p / "metrics.json").is_file()]
    if not folders and not named:
        raise DataFormatError(f"{sweep_dir}: no runs (numbered folders with .hydra/, or run folders with a metrics.json) in it")
    runs = [read_run(number, path) for number, path in folders] + [read_run(None, path) for path in named]
    if not folders:
        return runs, []
    expected = expected_jobs(sweep_dir) or folders[-1][0] + 1
    found = {number for number, _ in folders}
    return runs, [n for n in range(max(expected, folders[-1][0] + 1)) if n not in found]


def _value(metrics: dict, key: str) -> float:
    value = metrics.get(key, math.nan) if key == "pair_corr" else metrics[key]
    return float(statistics.mean(value)) if isinstance(value, list) else float(value)


def mean_sd(values: list[float]) -> tuple[float, float]:
    """Mean and sample standard deviation of runs' values (the deviation 0 for one run, or where a value
    is not finite: identity's PSNR on clean frames is inf)."""
    spread = len(values) > 1 and all(math.isfinite(v) for v in values)
    return statistics.mean(values), statistics.stdev(values) if spread else 0.0


def summarise(runs: list[Run], method: str = "model", kind: str = "pose") -> list[dict]:
    """One row per (configuration, sequence, scenario) of the runs of ``kind``: each metric's mean,
    sample standard deviation and values over the configuration's runs (a configuration: the values
    of the overrides the sweep varied, or a named run's folder).

    Dehazer evaluations also give one row per classical baseline (``identity``, ``clahe``, ...),
    over all runs: the reference every dehazer is judged against.
    """
    rows = []
    varied = varied_keys(runs)
    finished = [r for r in runs if r.metrics is not None and r.kind == kind]
    labelled = [(r.group(varied), method, r) for r in finished]
    if kind == "dehazer":
        baselines = sorted({m for r in finished for by in r.metrics[FRAMES].values() for m in by} - {"model"})
        labelled += [(name, name, r) for name in baselines for r in finished]
    labelled.sort(key=lambda item: item[0])
    for group, members in itertools.groupby(labelled, key=lambda item: item[0]):
        members = list(members)
        pairs = sorted({(seq, scen) for _, _, r in members for seq, by in r.metrics.items() for scen in by})
        for sequence, scenario in pairs:
            having = [(m, r) for _, m, r in members if m in r.metrics.get(sequence, {}).get(scenario, {})]
            row = {"group": group, "sequence": sequence, "scenario": scenario, "runs": len(having),
                   "seeds": [r.overrides.get("seed", "-") for _, r in having]}
            for key in METRICS[kind]:
                values = [_value(r.metrics[sequence][scenario][m], key) for m, r in having]
                mean, std = mean_sd(values)
                row[key] = {"mean": mean, "std": std, "values": values}
            rows.append(row)
    return rows


def pose_entries(sweep_dir: str | Path) -> Iterator[tuple[str, str, str, dict]]:
    """(model, sequence, scenario, {method: metrics}) of every finished pose run of a sweep; model is
    ``DU-VIO`` for runs that set ``dehazer.checkpoint``, else ``U-VIO`` (the studies' scripts group by it)."""
    for run in read_sweep(sweep_dir)[0]:
        if run.metrics is None or run.kind != "pose":
            continue
        model = "DU-VIO" if run.overrides.get("dehazer.checkpoint", "null") not in ("null", "") else "U-VIO"
        for sequence, by_scenario in run.metrics.items():
            for scenario, methods in by_scenario.items():
                yield model, sequence, scenario, methods
