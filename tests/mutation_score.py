"""The mutation score of the numerical core, from mutmut's results (``make mutation`` runs both).

Mutants read and judged are recorded in ``tests/judged_mutants.toml`` by what they change, not by
mutmut's positional names (which shift whenever a function gains a mutation site): each record is the
file, the function, the original line and the mutated line, a verdict and its reason.

- ``equivalent``: behaves exactly like the original on every input the code accepts;
- ``cuda-only``: a real change that only a CUDA device shows (a ``device=`` argument); counted apart
  as not checked here, never as equivalent.

A record that matches no mutant of the current code is stale, and the run fails naming it: the code
changed under it, and it must be judged again. A timeout counts as killed (the mutant changed
behaviour enough to hang a test). The score printed is the killed mutants over all mutants.

Usage: ``python -m tests.mutation_score [--stubs]`` after ``mutmut run`` (``--stubs`` prints a record
for each surviving mutant, to be judged).
"""

from __future__ import annotations

import ast
import collections
import difflib
import re
import subprocess
import sys
import tomllib
from dataclasses import dataclass
from pathlib import Path

JUDGED = Path(__file__).with_name("judged_mutants.toml")
MUTANTS = Path("mutants")
KILLED = {"killed", "timeout"}
UNCHECKED = {"not checked", "skipped"}
VERDICTS = ("equivalent", "cuda-only")
_NAME = re.compile(r"^(?P<module>.+?)\.(?P<function>x_.+|xǁ.+)__mutmut_(?P<number>\d+)$")


@dataclass(frozen=True)
class Change:
    """What a mutant changes: the lines it removes from a function and the lines it puts there."""

    file: str
    function: str
    original: str
    mutated: str


def split_name(mutant: str) -> tuple[str, str, str]:
    """``duvio.geometry.x_chain__mutmut_3`` -> (module, mangled function, number)."""
    match = _NAME.match(mutant)
    if match is None:
        raise ValueError(f"not a mutmut mutant name: {mutant}")
    return match["module"], match["function"], match["number"]


def readable_function(mangled: str) -> str:
    """``x_chain`` -> ``chain``; ``xǁTrainingOrderǁ__iter__`` -> ``TrainingOrder.__iter__``."""
    if mangled.startswith("xǁ"):
        _, cls, method = mangled.split("ǁ", 2)
        return f"{cls}.{method}"
    return mangled[2:]


def _functions(source: str) -> dict[str, str]:
    """Every function's source in a mutated file (mutmut keeps each variant as its own function)."""
    return {node.name: ast.get_source_segment(source, node) or ""
            for node in ast.walk(ast.parse(source)) if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef)}


def changes(names: list[str], root: Path = MUTANTS) -> dict[str, Change]:
    """``{mutant: Change}``: each mutant's function diffed against its ``__mutmut_orig``, in ``root``'s mutated sources."""
    found, sources = {}, {}
    for mutant in names:
        module, mangled, number = split_name(mutant)
        file = module.replace(".", "/") + ".py"
        if file not in sources:
            sources[file] = _functions((root / file).read_text())
        functions = sources[file]
        # each variant's def line carries its own name: named alike, a changed default argument shows
        original, mutated = (functions[f"{mangled}__mutmut_{variant}"].replace(f"{mangled}__mutmut_{variant}", mangled, 1).splitlines()
                             for variant in ("orig", number))
        removed, added = [], []
        for line in difflib.ndiff(original, mutated):
            if line.startswith("- "):
                removed.append(line[2:].strip())
            elif line.startswith("+ "):
                added.append(line[2:].strip())
        found[mutant] = Change(file, readable_function(mangled), "\n".join(removed), "\n".join(added))
    return found


@dataclass(frozen=True)
class Judgement:
    change: Change
    verdict: str
    reason: str


def read_judged(path: Path = JUDGED) -> list[Judgement]:
    """The records of ``judged_mutants.toml``.

    Raises:
        ValueError: a record without a key, or with an unknown verdict, naming its number.
    """
    records = tomllib.loads(path.read_text()).get("mutant", [])
    judged = []
    for number, record in enumerate(records, start=1):
        missing = {"file", "function", "original", "mutated", "verdict", "reason"} - set(record)
        if missing:
            raise ValueError(f"{path}: mutant record {number} lacks {sorted(missing)}")
        if record["verdict"] not in VERDICTS:
            raise ValueError(f"{path}: mutant record {number}: verdict {record['verdict']!r}, expected one of {VERDICTS}")
        change = Change(record["file"], record["function"], record["original"].strip(), record["mutated"].strip())
        judged.append(Judgement(change, record["verdict"], record["reason"]))
    return judged


def parse_results(text: str) -> dict[str, str]:
    """``{mutant: status}`` from ``mutmut results --all true``."""
    return dict(re.findall(r"^\s*(\S+__mutmut_\d+): (.+?)\s*$", text, flags=re.MULTILINE))


def verdicts(found: dict[str, Change], judged: list[Judgement]) -> tuple[dict[str, str], list[Judgement]]:
    """``{mutant: verdict}`` of the mutants some record describes, and the records that describe none (stale)."""
    by_change = {j.change: j for j in judged}
    matched = {mutant: by_change[change].verdict for mutant, change in found.items() if change in by_change}
    described = set(found.values())
    return matched, [j for j in judged if j.change not in described]


def score_table(results: dict[str, str], verdict: dict[str, str]) -> tuple[str, list[str], float]:
    """The per-module table, the surviving unjudged mutants, and the killed share of all mutants."""
    counts: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
    survivors = []
    for mutant, status in results.items():
        row = counts[split_name(mutant)[0]]
        row["mutants"] += 1
        if status in UNCHECKED:
            row["unchecked"] += 1
        elif status in KILLED:
            row["killed"] += 1
        elif mutant in verdict:
            row[verdict[mutant]] += 1
        else:
            row["alive"] += 1
            survivors.append(f"{mutant}: {status}")
    header = f"{'module':30} {'mutants':>7} {'killed':>6} {'equivalent':>10} {'cuda-only':>9} {'alive':>5} {'killed/all':>10}"
    lines = [header, "-" * len(header)]
    total: collections.Counter = collections.Counter()
    for module in [*sorted(counts), "all"]:
        row = total if module == "all" else counts[module]
        if module != "all":
            total.update(row)
        share = row["killed"] / row["mutants"] if row["mutants"] else float("nan")
        lines.append(f"{module:30} {row['mutants']:7d} {row['killed']:6d} {row['equivalent']:10d} {row['cuda-only']:9d} "
                     f"{row['alive']:5d} {share:10.1%}")
    if total["unchecked"]:
        lines.append(f"{total['unchecked']} mutants not checked yet: run `mutmut run` to the end")
    return "\n".join(lines), survivors, total["killed"] / total["mutants"] if total["mutants"] else float("nan")


def stub(mutant: str, change: Change) -> str:
    """A ``judged_mutants.toml`` record for ``mutant``, its verdict and reason left to fill in."""
    return (f"[[mutant]]  # {mutant}\nfile = {change.file!r}\nfunction = {change.function!r}\n"
            f"original = '''{change.original}'''\nmutated = '''{change.mutated}'''\nverdict = \"\"\nreason = \"\"\n")


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    mutmut = Path(sys.executable).with_name("mutmut")
    text = subprocess.run([str(mutmut), "results", "--all", "true"], capture_output=True, text=True, check=True).stdout
    results = parse_results(text)
    found = changes(sorted(results))
    verdict, stale = verdicts(found, read_judged())
    table, survivors, share = score_table(results, verdict)
    print(table)
    judged = sum(v == "equivalent" for v in verdict.values())
    print(f"\nkilled {share:.1%} of all mutants; {judged} judged equivalent, "
          f"{sum(v == 'cuda-only' for v in verdict.values())} real on CUDA only (not checked here)")
    if survivors:
        print("\nsurviving, not judged:\n  " + "\n  ".join(survivors))
        if "--stubs" in argv:
            print("\n" + "\n".join(stub(m.split(":")[0], found[m.split(":")[0]]) for m in survivors))
    if stale:
        print(f"\n{JUDGED.name} describes {len(stale)} change(s) no mutant of the current code makes (judge them again):")
        for judgement in stale:
            print(f"  {judgement.change.file} {judgement.change.function}: {judgement.change.original!r} -> {judgement.change.mutated!r}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
