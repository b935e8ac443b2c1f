"""The mutation score of the numerical core, from mutmut's results (``make mutation`` runs both).

Mutants named in ``tests/equivalent_mutants.txt`` were read and judged to behave exactly like the
original code (the reason is on their line); they are left out of the score. A timeout counts as
killed (the mutant changed behaviour enough to hang a test).
"""

from __future__ import annotations

import collections
import re
import subprocess
import sys
from pathlib import Path

EQUIVALENT = Path(__file__).with_name("equivalent_mutants.txt")
KILLED = {"killed", "timeout"}
UNCHECKED = {"not checked", "skipped"}


def read_equivalent(path: Path = EQUIVALENT) -> dict[str, str]:
    """``{mutant: reason}`` from lines ``name  # reason``."""
    judged = {}
    for line in path.read_text().splitlines():
        name, _, reason = line.partition("#")
        if name.strip():
            judged[name.strip()] = reason.strip()
    return judged


def parse_results(text: str) -> dict[str, str]:
    """``{mutant: status}`` from ``mutmut results --all true``."""
    return dict(re.findall(r"^\s*(\S+): (.+?)\s*$", text, flags=re.MULTILINE))


def module_of(mutant: str) -> str:
    return re.split(r"\.x(?:_|ǁ)", mutant, maxsplit=1)[0]


def score_table(results: dict[str, str], equivalent: dict[str, str]) -> tuple[str, list[str], float]:
    """The per-module table, the surviving non-equivalent mutants, and the overall score."""
    counts: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
    survivors = []
    for mutant, status in results.items():
        row = counts[module_of(mutant)]
        if status in UNCHECKED:
            row["unchecked"] += 1
        elif mutant in equivalent:
            row["equivalent"] += 1
        elif status in KILLED:
            row["killed"] += 1
        else:
            row["alive"] += 1
            survivors.append(f"{mutant}: {status}")
    header = f"{'module':34} {'mutants':>7} {'equivalent':>10} {'killed':>6} {'alive':>5} {'score':>6}"
    lines = [header, "-" * len(header)]
    total = collections.Counter()
    for module in sorted(counts) + ["all"]:
        row = total if module == "all" else counts[module]
        if module != "all":
            total.update(row)
        judged = row["killed"] + row["alive"]
        score = row["killed"] / judged if judged else float("nan")
        lines.append(f"{module:34} {sum(row.values()):7d} {row['equivalent']:10d} {row['killed']:6d} {row['alive']:5d} {score:6.1%}")
    if total["unchecked"]:
        lines.append(f"{total['unchecked']} mutants not checked yet: run `mutmut run` to the end")
    judged = total["killed"] + total["alive"]
    return "\n".join(lines), survivors, total["killed"] / judged if judged else float("nan")


def main() -> int:
    mutmut = Path(sys.executable).with_name("mutmut")
    text = subprocess.run([str(mutmut), "results", "--all", "true"], capture_output=True, text=True, check=True).stdout
    results = parse_results(text)
    equivalent = read_equivalent()
    stale = sorted(set(equivalent) - set(results))
    table, survivors, _ = score_table(results, equivalent)
    print(table)
    if survivors:
        print("\nsurviving (not judged equivalent):\n  " + "\n  ".join(survivors))
    if stale:
        print("\nequivalent_mutants.txt names mutants mutmut no longer makes (code changed): " + ", ".join(stale))
    return 0


if __name__ == "__main__":
    sys.exit(main())
