"""One run per run dir, and disk or permission errors as one line naming the path."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap

import pytest

from duvio.errors import RunDirBusy, require_space, reserve, run_dir_lock
from tests.conftest import run_cli, tiny_overrides

HOLDER = textwrap.dedent("""
    import sys
    from pathlib import Path
    from duvio.errors import run_dir_lock

    with run_dir_lock(Path(sys.argv[1]), "holder"):
        print("locked", flush=True)
        sys.stdin.readline()  # held until the test says so, or kills this process
""")


def _holder(run_dir) -> subprocess.Popen:
    process = subprocess.Popen([sys.executable, "-c", HOLDER, str(run_dir)], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert process.stdout.readline().strip() == "locked"
    return process


def test_a_second_command_into_a_locked_run_dir_is_refused_naming_the_holder(tmp_path):
    run_dir = tmp_path / "run"
    holder = _holder(run_dir)
    try:
        with pytest.raises(RunDirBusy, match=rf"{run_dir}: in use by another run \(pid {holder.pid}: holder"):
            with run_dir_lock(run_dir, "second"):
                pass
        result = run_cli("duvio-eval", f"ckpt_path={tmp_path / 'any.ckpt'}", f"hydra.run.dir={run_dir}", cwd=tmp_path, ok=False)
        assert result.returncode == 1 and "Traceback" not in result.stderr
        assert result.stderr.strip().splitlines()[-1].startswith(f"duvio-eval: error: {run_dir}: in use by another run (pid {holder.pid}")
    finally:
        holder.communicate("\n", timeout=60)
    with run_dir_lock(run_dir, "third"):  # released when its holder finished
        assert (run_dir / ".duvio.lock").read_text().startswith(f"pid {os.getpid()}: third")


def test_the_lock_of_a_killed_run_is_taken_over_with_a_warning(tmp_path, caplog):
    run_dir = tmp_path / "run"
    holder = _holder(run_dir)
    os.kill(holder.pid, signal.SIGKILL)
    holder.wait(timeout=60)
    with caplog.at_level("WARNING", logger="duvio.errors"):
        with run_dir_lock(run_dir, "after"):
            pass
    assert f"taking over the lock of a process that is gone (pid {holder.pid}: holder" in caplog.text


def test_free_space_is_checked_up_front_and_space_reserved(small_disk):
    disk = small_disk(2**20)
    with pytest.raises(OSError, match=r"the cache needs 2.0 MiB, 1.0 MiB free") as raised:
        require_space(disk, 2 * 2**20, "the cache")
    assert raised.value.errno == 28 and raised.value.filename == str(disk)
    target = disk / "file"
    target.write_bytes(b"")
    with pytest.raises(OSError, match="reserving 2.0 MiB") as raised:
        reserve(target, 2 * 2**20)
    assert raised.value.filename == str(target)


def test_a_read_only_or_full_disk_is_one_line_naming_the_path(small_disk, tmp_path):
    read_only = small_disk(2**20, "ro", read_only=True)
    result = run_cli("duvio-synth", f"out_dir={read_only / 'data'}", "sequences=[1]", "num_frames=5", "seabed_texels=256",
                     f"hydra.run.dir={tmp_path / 'run'}", cwd=tmp_path, ok=False)
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert result.stderr.strip().splitlines()[-1] == f"duvio-synth: error: {read_only / 'data'}: Read-only file system"


def test_a_full_disk_while_caching_ends_the_command_in_one_line(tiny_dataset, small_disk, tmp_path):
    disk = small_disk(4 * 2**20)
    result = run_cli("duvio-train", "experiment=quickstart", f"data.root={tiny_dataset[0]}", f"data.cache_dir={disk}", "data.cache_size=null",
                     "data.train_sequences=[1]", "data.val_sequences=[7]", "data.num_workers=0", "trainer.enable_progress_bar=false",
                     f"hydra.run.dir={tmp_path / 'run'}", cwd=tmp_path, ok=False)
    assert result.returncode == 1 and "Traceback" not in result.stderr and "Bus error" not in result.stderr
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith(f"duvio-train: error: {disk}: No space left on device: the frame cache of ") and "MiB free" in last


def test_a_full_disk_while_checkpointing_ends_the_command_in_one_line_and_leaves_no_partial_checkpoint(tiny_dataset, small_disk, tmp_path):
    run_dir = small_disk(3 * 2**20)  # less than one checkpoint of the quickstart network with its optimiser state
    result = run_cli("duvio-train", "experiment=quickstart", "trainer.max_epochs=1", *tiny_overrides(tiny_dataset[0], tmp_path / "cache"),
                     f"hydra.run.dir={run_dir}", cwd=tmp_path, ok=False)
    assert result.returncode == 1 and "Traceback" not in result.stderr
    last = result.stderr.strip().splitlines()[-1]
    assert last.startswith(f"duvio-train: error: {run_dir / 'checkpoints'}: No space left on device: the checkpoint "), last
    assert not list((run_dir / "checkpoints").glob("*.ckpt")) and not list((run_dir / "checkpoints").glob(".*tmp*"))


def _without(monkeypatch, prefix: str) -> None:
    """Imports of ``prefix`` fail from here on, as where its extra is not installed."""
    import importlib

    real = importlib.import_module

    def import_module(name, *args):
        if name.startswith(prefix):
            raise ImportError(f"No module named {name!r}")
        return real(name, *args)

    monkeypatch.setattr(importlib, "import_module", import_module)


def test_a_command_without_its_extra_names_the_extra_and_the_install(monkeypatch, tiny_dataset, tmp_path):
    from duvio.cli import data as data_cli
    from duvio.data import rosbag

    _without(monkeypatch, "rosbags")
    rosbag._rosbags.cache_clear()
    try:
        with pytest.raises(SystemExit) as stop:
            data_cli.main(["degrade", "--root", str(tiny_dataset[0]), "--out", str(tmp_path / "out"), "--sequence", "7", "--scenario", "original",
                           "--format", "rosbag"])
    finally:
        rosbag._rosbags.cache_clear()
    assert str(stop.value.code) == ("duvio-data: error: reading and writing ROS bags needs the 'ros' extra "
                                    "(rosbags.rosbag1 is not installed): pip install 'duvio[ros]'")
    assert not list((tmp_path / "out").glob("*.bag"))


def test_the_onnx_export_without_its_extra_names_it(monkeypatch, tmp_path):
    from duvio.deploy import export_task
    from duvio.errors import MissingExtra
    from duvio.tasks.pose import PoseTask
    from tests.models.test_vio import SIZE, SMALL

    _without(monkeypatch, "onnxscript")
    task = PoseTask(frames={"image_size": list(SIZE), "cache_size": None}, model=SMALL)
    with pytest.raises(MissingExtra, match=r"the ONNX export needs the 'export' extra .*pip install 'duvio\[export\]'"):
        export_task(task, tmp_path / "out", ("onnx",))
    assert not list((tmp_path / "out").glob("*.onnx"))
    assert [p.name for p in export_task(task, tmp_path / "ts", ("torchscript",))] == ["pose_step.pt"]  # needs no extra


def test_every_command_has_the_one_version_and_duvio_release_reports_a_bad_file_in_one_line(tmp_path, monkeypatch, capsys):
    import importlib
    import tomllib
    from pathlib import Path

    import duvio

    project = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())["project"]
    assert duvio.__version__ == project["version"]
    for command, target in project["scripts"].items():
        module, function = target.split(":")
        main = getattr(importlib.import_module(module), function)
        monkeypatch.setattr(sys, "argv", [command, "--version"])
        try:
            main()  # a Hydra app answers before Hydra starts
        except SystemExit as stop:  # argparse's version action
            assert stop.code == 0, command
        assert capsys.readouterr().out.strip() == f"{command} {project['version']}", command
    (tmp_path / "empty.ckpt").write_bytes(b"")
    result = run_cli("duvio-release", "--ckpt", str(tmp_path / "empty.ckpt"), "--out", str(tmp_path / "out.ckpt"), cwd=tmp_path, ok=False)
    assert result.returncode == 1 and "Traceback" not in result.stderr and not (tmp_path / "out.ckpt").exists()
    assert result.stderr.strip().splitlines()[-1] == f"duvio-release: error: {tmp_path / 'empty.ckpt'}: empty file, not a checkpoint"


def test_a_logger_without_its_package_names_the_extra(monkeypatch, tmp_path):
    from duvio.errors import MissingExtra
    from duvio.training.fit import build_loggers

    monkeypatch.setitem(sys.modules, "wandb", None)  # import wandb now fails
    with pytest.raises(MissingExtra, match=r"logger wandb needs the 'loggers' extra .*pip install 'duvio\[loggers\]'"):
        build_loggers({"csv": {"_target_": "lightning.pytorch.loggers.CSVLogger"},
                       "wandb": {"_target_": "lightning.pytorch.loggers.WandbLogger"}}, tmp_path)
    assert not (tmp_path / "lightning_logs").exists()  # nothing was built


@pytest.mark.parametrize("command", ["export", "stream", "release"])
def test_every_checkpoint_reading_tool_refuses_an_empty_or_foreign_file_in_one_line(command, tiny_dataset, tmp_path):
    import importlib

    import torch

    main = importlib.import_module(f"duvio.cli.{command}").main
    (tmp_path / "empty.ckpt").write_bytes(b"")
    torch.save({"weights": torch.zeros(2)}, tmp_path / "foreign.ckpt")
    for name, problem in (("empty.ckpt", "empty file, not a checkpoint"), ("foreign.ckpt", "not a ")):
        rest = {"export": ["--out", str(tmp_path / "out")], "release": ["--out", str(tmp_path / "out.ckpt")],
                "stream": ["--root", str(tiny_dataset[0]), "--sequence", "7"]}[command]
        with pytest.raises(SystemExit) as stop:
            main(["--ckpt", str(tmp_path / name), *rest])
        assert str(stop.value).startswith(f"duvio-{command}: error: {tmp_path / name}: {problem}"), stop.value
    assert not (tmp_path / "out").exists() and not (tmp_path / "out.ckpt").exists()


def test_duvio_eval_refuses_a_checkpoint_without_hyperparameters_naming_it(tmp_path):
    import torch

    from duvio.errors import DataFormatError
    from duvio.evaluation.runs import evaluate_checkpoint
    from duvio.config import compose_command

    torch.save({"state_dict": {"net.w": torch.zeros(2)}}, tmp_path / "weights_only.ckpt")
    with pytest.raises(DataFormatError, match=rf"^{tmp_path / 'weights_only.ckpt'}: not a duvio-train checkpoint \(no hyper_parameters\)$"):
        evaluate_checkpoint(compose_command("eval", [f"ckpt_path={tmp_path / 'weights_only.ckpt'}", "scenarios=[original]"]), tmp_path / "eval")
    assert not (tmp_path / "eval" / "metrics.json").exists()
