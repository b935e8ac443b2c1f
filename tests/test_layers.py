"""The package's layers only point down: import-linter's contract in pyproject.toml, with no exceptions."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
LINT = Path(sys.executable).parent / "lint-imports"


def _lint(root: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(root)}  # this tree's duvio, not the installed one
    return subprocess.run([str(LINT), "--config", str(root / "pyproject.toml"), "--no-cache"], cwd=root, env=env,
                          capture_output=True, text=True, timeout=300)


def test_the_layer_contract_holds_with_no_exceptions():
    contracts = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["importlinter"]["contracts"]
    assert [c["type"] for c in contracts] == ["layers"] and not any("ignore_imports" in c for c in contracts)
    result = _lint(REPO)
    assert result.returncode == 0, result.stdout[-3000:]
    assert "1 kept, 0 broken" in result.stdout


def test_an_import_that_points_up_breaks_it(tmp_path):
    shutil.copytree(REPO / "duvio", tmp_path / "duvio", ignore=shutil.ignore_patterns("__pycache__"))
    shutil.copy(REPO / "pyproject.toml", tmp_path / "pyproject.toml")
    sync = tmp_path / "duvio" / "data" / "sync.py"
    sync.write_text(sync.read_text() + "\nfrom duvio.evaluation import metrics  # reading data must not need evaluation\n")
    result = _lint(tmp_path)
    assert result.returncode != 0 and "0 kept, 1 broken" in result.stdout
    assert "duvio.data.sync -> duvio.evaluation.metrics" in result.stdout
