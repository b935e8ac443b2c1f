"""A Hydra multirun's runs, read back: what each run overrode, its ``metrics.json``, or why it has
none; seeds grouped into mean and spread (``duvio-report``)."""

from __future__ import annotations

import itertools
import math
import statistics
from dataclasses import dataclass
from pathlib import Path

import yaml

from duvio.errors import DataFormatError
from duvio.evaluation.report import read_metrics

METRICS = ("ate_rmse_m", "trans_rmse_m", "rot_rmse_deg")
"""What the report tabulates (per-third RMSEs are averaged over the thirds)."""
GROUPED_OUT = ("seed",)
"""Overrides that repeat a configuration rather than change it."""


@dataclass(frozen=True)
class Run:
    """One job of a sweep: its folder, the overrides it ran with, and its metrics or the reason it has none."""

    number: int
    path: Path
    overrides: dict[str, str]
    metrics: dict | None
    problem: str | None

    def group(self, varied: set[str]) -> str:
        """The run's values of the ``varied`` overrides, those of :data:`GROUPED_OUT` left out (``all`` if none)."""
        kept = [f"{k}={v}" for k, v in sorted(self.overrides.items()) if k in varied and k not in GROUPED_OUT]
        return " ".join(kept) or "all"


def varied_keys(runs: list[Run]) -> set[str]:
    """The overrides whose values differ between the runs (or that some runs lack)."""
    keys = {k for r in runs for k in r.overrides}
    return {k for k in keys if len({r.overrides.get(k) for r in runs}) > 1}


def _overrides(path: Path) -> dict[str, str]:
    entries = yaml.safe_load(path.read_text()) or []
    return dict(str(e).lstrip("+~").split("=", 1) for e in entries if "=" in str(e))


def _last_line(paths: list[Path]) -> str:
    """The last non-empty line of the first of ``paths`` (a run's logs), or ``no log``."""
    lines = [line for line in paths[0].read_text(errors="replace").splitlines() if line.strip()] if paths else []
    return lines[-1].strip()[-200:] if lines else "no log"


def read_run(number: int, path: Path) -> Run:
    """A run folder: ``.hydra/overrides.yaml`` and ``metrics.json`` (or the last line of its log)."""
    overrides = _overrides(path / ".hydra" / "overrides.yaml")
    metrics_file = path / "metrics.json"
    if not metrics_file.is_file():
        return Run(number, path, overrides, None, f"no metrics.json (last log line: {_last_line(sorted(path.glob('*.log')))})")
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
    """The runs of a multirun folder (numbered sub-folders with ``.hydra/``) and the job numbers missing."""
    sweep_dir = Path(sweep_dir)
    if not sweep_dir.is_dir():
        raise FileNotFoundError(f"{sweep_dir}: no such sweep folder")
    folders = sorted((int(p.name), p) for p in sweep_dir.iterdir() if p.is_dir() and p.name.isdigit() and (p / ".hydra").is_dir())
    if not folders:
        raise DataFormatError(f"{sweep_dir}: no runs (numbered folders with .hydra/) in it; is it a Hydra multirun folder?")
    runs = [read_run(number, path) for number, path in folders]
    expected = expected_jobs(sweep_dir) or folders[-1][0] + 1
    found = {number for number, _ in folders}
    return runs, [n for n in range(max(expected, folders[-1][0] + 1)) if n not in found]


def _value(metrics: dict, key: str) -> float:
    value = metrics[key]
    return float(statistics.mean(value)) if isinstance(value, list) else float(value)


def summarise(runs: list[Run], method: str = "model") -> list[dict]:
    """One row per (configuration, sequence, scenario): each metric's mean, sample standard deviation and
    values over the configuration's runs (a configuration: the values of the overrides the sweep varied)."""
    rows = []
    varied = varied_keys(runs)
    finished = [r for r in runs if r.metrics is not None]
    for group, members in itertools.groupby(sorted(finished, key=lambda r: r.group(varied)), key=lambda r: r.group(varied)):
        members = list(members)
        pairs = sorted({(seq, scen) for r in members for seq, by in r.metrics.items() for scen in by})
        for sequence, scenario in pairs:
            having = [r for r in members if scenario in r.metrics.get(sequence, {}) and method in r.metrics[sequence][scenario]]
            row = {"group": group, "sequence": sequence, "scenario": scenario, "runs": len(having),
                   "seeds": [r.overrides.get("seed", "-") for r in having]}
            for key in METRICS:
                values = [_value(r.metrics[sequence][scenario][method], key) for r in having]
                row[key] = {"mean": statistics.mean(values), "std": statistics.stdev(values) if len(values) > 1 else 0.0, "values": values}
            rows.append(row)
    return rows
