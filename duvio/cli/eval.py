"""``duvio-eval``: run a checkpoint over whole test sequences under several scenarios, with baselines."""

from __future__ import annotations

from pathlib import Path

import hydra

from duvio.cli import command_parser, hydra_command, hydra_run_dir, user_errors
from duvio.config import CONF_DIR, EvalConfig
from duvio.evaluation.report import compare
from duvio.evaluation.runs import evaluate_checkpoint


def compare_main(argv: list[str] | None = None) -> int:
    """``duvio-compare A/metrics.json B/metrics.json --names U-VIO DU-VIO``: the models side by side."""
    parser = command_parser("duvio-compare", compare_main.__doc__)
    parser.add_argument("metrics", nargs="+", type=Path, help="metrics.json files of duvio-eval")
    parser.add_argument("--names", nargs="+", help="one label per file (default: the parent folder names)")
    args = parser.parse_args(argv)
    names = args.names or [p.parent.name for p in args.metrics]
    if len(names) != len(args.metrics):
        parser.error("give one name per metrics file")
    missing = [str(p) for p in args.metrics if not p.is_file()]
    if missing:
        parser.error(f"not found: {', '.join(missing)}")
    with user_errors("duvio-compare"):
        print(compare(args.metrics, names))
    return 0


@hydra_command("duvio-eval")
@hydra.main(version_base="1.3", config_path=CONF_DIR, config_name="eval")
def main(cfg: EvalConfig) -> None:
    with hydra_run_dir("duvio-eval") as run_dir:
        evaluate_checkpoint(cfg, run_dir)


if __name__ == "__main__":
    main()
