"""``duvio-report SWEEP_DIR``: Markdown tables and PNG figures of a Hydra multirun's runs, or of a
folder of named runs such as ``make demo``'s (each with the ``metrics.json`` that ``duvio-train
test_scenarios=[...]``, ``duvio-eval`` or ``duvio-eval-dehazer`` writes), seeds grouped into mean
and spread; runs without metrics and missing jobs are named, not fatal."""

from __future__ import annotations

import sys
from pathlib import Path

from duvio.cli import command_parser, user_errors
from duvio.errors import atomic_path
from duvio.evaluation.sweep import METRICS, read_sweep, summarise, varied_keys
from duvio.visualization import grouped_bars

LABELS = {"ate_rmse_m": "ATE (m)", "trans_rmse_m": "translation RMSE per third, mean (m)", "rot_rmse_deg": "rotation RMSE per third, mean (deg)",
          "psnr": "PSNR (dB)", "ssim": "SSIM", "pair_corr": "frame-change correlation"}
TITLES = {"pose": "Odometry", "dehazer": "Dehazers (the baselines' rows: every run's)"}


def _table(kind: str, rows: list[dict], method: str) -> list[str]:
    metrics = METRICS[kind]
    header = " | ".join(LABELS[m] for m in metrics)
    what = f"method `{method}`, " if kind == "pose" else ""
    lines = ["", f"## {TITLES[kind]}: mean ± standard deviation over the runs ({what}seeds grouped)", "",
             f"| configuration | sequence | scenario | runs | {header} |", "|---|---|---|---|" + "---|" * len(metrics)]
    for row in rows:
        cells = " | ".join(f"{row[m]['mean']:.4g} ± {row[m]['std']:.2g}" for m in metrics)
        lines.append(f"| {row['group']} | {row['sequence']} | {row['scenario']} | {row['runs']} | {cells} |")
    lines += ["", "Per-run values (in seed order of each row):", ""]
    for row in rows:
        values = "; ".join(f"{m}: " + ", ".join(f"{v:.4g}" for v in row[m]["values"]) for m in metrics)
        lines.append(f"- {row['group']} / {row['sequence']} / {row['scenario']} (seeds {', '.join(map(str, row['seeds']))}): {values}")
    return lines + ["", *[f"![{LABELS[m]}](report_{m}.png)" for m in metrics]]


def markdown(sweep_dir: Path, runs: list, missing: list[int], tables: dict[str, list[dict]], method: str) -> str:
    """The report's text: what ran, what did not, and one row per (configuration, sequence, scenario) of each kind."""
    done = sum(r.metrics is not None for r in runs)
    lines = [f"# Runs in {sweep_dir}", "", f"{done} of {len(runs) + len(missing)} runs have metrics."]
    problems = [r for r in runs if r.metrics is None]
    if problems or missing:
        lines += ["", "## Runs without metrics", ""]
        varied = varied_keys(runs)
        lines += [f"- run {r.path.name} (`{r.group(varied)}`, seed {r.overrides.get('seed', '-')}): {r.problem}" for r in problems]
        lines += [f"- run {n}: no folder (the job never started or its folder was removed)" for n in missing]
    for kind, rows in tables.items():
        lines += _table(kind, rows, method)
    return "\n".join(lines) + "\n"


def write_report(sweep_dir: str | Path, method: str = "model") -> Path:
    """Writes ``report.md`` and ``report_<metric>.png`` into the folder; returns the Markdown file."""
    sweep_dir = Path(sweep_dir)
    runs, missing = read_sweep(sweep_dir)
    tables = {kind: rows for kind in METRICS if (rows := summarise(runs, method, kind))}
    for kind, rows in tables.items():
        for metric in METRICS[kind]:
            with atomic_path(sweep_dir / f"report_{metric}.png") as tmp:
                grouped_bars(rows, metric, LABELS[metric]).savefig(tmp, format="png", dpi=120)
    with atomic_path(sweep_dir / "report.md") as tmp:
        Path(tmp).write_text(markdown(sweep_dir, runs, missing, tables, method))
    return sweep_dir / "report.md"


def main(argv: list[str] | None = None) -> int:
    parser = command_parser("duvio-report", __doc__)
    parser.add_argument("sweep_dir", type=Path, help="a Hydra multirun folder (hydra.sweep.dir) or a folder of run folders")
    parser.add_argument("--method", default="model", help="which method of metrics.json (model, zero_motion, mean_motion, survey_prior, imu_only, ...)")
    args = parser.parse_args(argv)
    with user_errors("duvio-report"):
        report = write_report(args.sweep_dir, args.method)
    print(report.read_text())
    print(f"wrote {report} and its figures")
    return 0


if __name__ == "__main__":
    sys.exit(main())
