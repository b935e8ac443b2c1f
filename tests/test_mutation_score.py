"""The mutation score's records are keyed by what a mutant changes, so renumbered mutants keep their
verdicts and a record that no longer matches any mutant is reported as stale."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.mutation_score import Change, changes, read_judged, score_table, verdicts

ORIGINAL = '''
def x_scale__mutmut_orig(values, factor):
    total = sum(values)
    return [v * factor / total for v in values]
'''
VARIANTS = {
    "divide": '''
def x_scale__mutmut_{n}(values, factor):
    total = sum(values)
    return [v / factor / total for v in values]
''',
    "none": '''
def x_scale__mutmut_{n}(values, factor):
    total = None
    return [v * factor / total for v in values]
''',
}


def _mutants(root: Path, order: list[str]) -> list[str]:
    """A mutmut-like mutated file whose variants are numbered in ``order``."""
    source = ORIGINAL + "".join(VARIANTS[kind].format(n=n) for n, kind in enumerate(order, start=1))
    (root / "duvio").mkdir(parents=True, exist_ok=True)
    (root / "duvio" / "geometry.py").write_text(source)
    return [f"duvio.geometry.x_scale__mutmut_{n}" for n in range(1, len(order) + 1)]


def _judged(path: Path, mutated: str) -> Path:
    path.write_text(f"""[[mutant]]
file = "duvio/geometry.py"
function = "scale"
original = "total = sum(values)"
mutated = "{mutated}"
verdict = "equivalent"
reason = "for the test"
""")
    return path


def test_a_verdict_follows_its_change_when_mutmut_renumbers_the_mutants(tmp_path):
    judged = read_judged(_judged(tmp_path / "judged.toml", "total = None"))
    for order in (["divide", "none"], ["none", "divide"]):  # a new mutation site upstream shifts the numbers
        names = _mutants(tmp_path / "mutants", order)
        found = changes(names, tmp_path / "mutants")
        matched, stale = verdicts(found, judged)
        (none,) = [name for name, kind in zip(names, order) if kind == "none"]
        assert matched == {none: "equivalent"} and not stale
        assert found[none] == Change("duvio/geometry.py", "scale", "total = sum(values)", "total = None")
    table, survivors, share = score_table(dict.fromkeys(names, "survived"), matched)
    assert survivors == [f"{[n for n in names if n != none][0]}: survived"] and share == 0.0
    assert "duvio.geometry" in table


def test_a_record_no_mutant_makes_any_more_is_stale(tmp_path):
    names = _mutants(tmp_path / "mutants", ["divide", "none"])
    judged = read_judged(_judged(tmp_path / "judged.toml", "total = len(values)"))  # the code changed under it
    matched, stale = verdicts(changes(names, tmp_path / "mutants"), judged)
    assert not matched and [j.change.mutated for j in stale] == ["total = len(values)"]


def test_a_record_with_an_unknown_verdict_is_refused(tmp_path):
    path = _judged(tmp_path / "judged.toml", "total = None")
    path.write_text(path.read_text().replace('verdict = "equivalent"', 'verdict = "probably fine"'))
    with pytest.raises(ValueError, match="mutant record 1: verdict 'probably fine'"):
        read_judged(path)


def test_every_committed_record_names_a_line_the_current_code_still_has():
    """Without a mutmut run (CI has none): each judged mutant's original line is still in its function,
    so an edit under a record shows here, not only at the next ``make mutation``."""
    import ast

    repo = Path(__file__).resolve().parents[1]
    judged = read_judged()
    assert len(judged) > 30 and {j.verdict for j in judged} == {"equivalent", "cuda-only"}
    for judgement in judged:
        change = judgement.change
        tree = ast.parse((repo / change.file).read_text())
        name = change.function.split(".")[-1]
        sources = [ast.get_source_segment((repo / change.file).read_text(), node) for node in ast.walk(tree)
                   if isinstance(node, ast.FunctionDef) and node.name == name]
        assert sources, f"{change.file}: no function {change.function}"
        lines = {line.strip() for source in sources for line in source.splitlines()}
        original = change.original.replace(f"def x_{name}(", f"def {name}(")
        assert all(line in lines for line in original.splitlines()), f"{change.file} {change.function}: {change.original!r} is gone"
        assert judgement.reason
