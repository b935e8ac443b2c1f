"""The built wheel, installed outside the source tree, runs the main commands from an empty folder."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
RELEASED = REPO / "experiments" / "motion_from_images" / "uvio_motion.ckpt"


def _run(args: list[str], cwd: Path, env: dict | None = None) -> subprocess.CompletedProcess:
    result = subprocess.run(args, cwd=cwd, capture_output=True, text=True, env=env, timeout=600)
    assert result.returncode == 0, " ".join(map(str, args)) + "\n" + result.stdout[-2000:] + result.stderr[-4000:]
    return result


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    source, out = tmp_path_factory.mktemp("source"), tmp_path_factory.mktemp("wheel")
    for name in ("duvio", "conf"):  # built from a copy: setuptools writes build/ beside the sources
        shutil.copytree(REPO / name, source / name, ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("pyproject.toml", "README.md", "LICENSE"):
        shutil.copy(REPO / name, source / name)
    _run([sys.executable, "-m", "pip", "wheel", "--quiet", "--no-deps", "--no-build-isolation", "-w", str(out), str(source)], cwd=out)
    (built,) = out.glob("duvio-*.whl")
    return built


def test_the_wheel_holds_every_module_and_config(wheel):
    names = set(zipfile.ZipFile(wheel).namelist())
    modules = {p.relative_to(REPO).as_posix() for p in (REPO / "duvio").rglob("*.py")}
    configs = {"duvio/" + p.relative_to(REPO).as_posix() for p in (REPO / "conf").rglob("*.yaml")}
    assert modules <= names, sorted(modules - names)[:5]
    assert configs <= names, sorted(configs - names)[:5]
    assert "duvio/conf/train.yaml" in names and "duvio/conf/experiment/quickstart.yaml" in names


def test_the_installed_wheel_synthesises_evaluates_and_scores(wheel, tmp_path):
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)], cwd=tmp_path)
    site = Path(sysconfig.get_path("purelib", vars={"base": str(venv), "platbase": str(venv)}))
    # this environment's dependencies (torch, lightning, ...) without its editable duvio: a plain
    # path in a .pth file is added to sys.path, but the .pth files inside it are not run
    (site / "dependencies.pth").write_text(sysconfig.get_path("purelib") + "\n")
    _run([sys.executable, "-m", "pip", "--python", str(venv / "bin" / "python"), "install", "--quiet", "--no-deps", str(wheel)], cwd=tmp_path)
    work = tmp_path / "empty"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if not k.startswith(("DUVIO_", "PYTHONPATH"))}
    where = _run([str(venv / "bin" / "python"), "-c", "import duvio.config as c; print(c.__file__); print(c.CONF_DIR)"], work, env)
    module_file, conf_dir = where.stdout.split()
    assert module_file.startswith(str(site)) and conf_dir == str(site / "duvio" / "conf")  # not the checkout's
    bin_ = venv / "bin"
    _run([str(bin_ / "duvio-synth"), "out_dir=data", "sequences=[7]", "num_frames=16", "seabed_texels=256", "progress=false",
          "hydra.run.dir=runs/synth"], work, env)
    tiny = ["data.root=data/synthetic", "data.train_sequences=[7]", "data.val_sequences=[7]", "data.test_sequences=[7]",
            "data.num_workers=0", "data.batch_size=2", "data.seq_len=3"]
    # the released weights, from the documented path in the checkout (duvio-train composes its configs the same way,
    # from the installed CONF_DIR, and trains in tests/test_presets.py)
    _run([str(bin_ / "duvio-eval"), f"ckpt_path={RELEASED}", *tiny, "scenarios=[original]", "progress=false",
          "hydra.run.dir=runs/eval"], work, env)
    (estimate,) = (work / "runs" / "eval" / "trajectories").glob("h07_original_est.tum")
    scored = _run([str(bin_ / "duvio-score"), str(estimate), "--gt", "data/synthetic", "--sequence", "7", "--out", "runs/score"], work, env)
    assert (work / "runs" / "score" / "metrics.json").is_file() and "ate" in scored.stdout.lower()
