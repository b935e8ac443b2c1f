"""Checkpoints: a full disk or a kill at any moment of a write leaves the old file or the new one;
a resume skips an unreadable last.ckpt for the newest readable checkpoint, and says so."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap

import pytest
import torch

from duvio.errors import DataFormatError, read_torch_file
from duvio.training.checkpoint_io import AtomicCheckpointIO
from duvio.training.fit import resume_point


def _checkpoint(k: int, size: int = 1000) -> dict:
    return {"epoch": k, "state_dict": {"w": torch.full((size,), float(k))}}


def test_a_full_disk_leaves_the_previous_checkpoint_whole(small_disk):
    disk = small_disk(2**20)
    path = disk / "checkpoints" / "last.ckpt"
    io = AtomicCheckpointIO()
    io.save_checkpoint(_checkpoint(1), path)
    with pytest.raises(OSError) as raised:
        io.save_checkpoint(_checkpoint(2, size=2**20), path)  # 4 MiB of weights on a 1 MiB disk
    assert raised.value.errno == 28
    assert read_torch_file(path, "checkpoint")["epoch"] == 1
    assert [p.name for p in path.parent.iterdir()] == ["last.ckpt"]  # no partial file under any name


WRITER = textwrap.dedent("""
    import io, sys, time
    import torch
    from duvio.training import checkpoint_io

    path, stop_at = sys.argv[1], int(sys.argv[2])

    class StoppingFile(io.FileIO):  # the temporary file: takes the first stop_at bytes, then hangs until killed
        def write(self, data):
            written = super().write(bytes(data)[:stop_at])
            self.flush()
            print("stopped", flush=True)
            time.sleep(600)
            return written

    checkpoint_io.AtomicCheckpointIO().save_checkpoint({"epoch": 1, "w": torch.ones(4096)}, path)
    checkpoint_io.open = lambda file, mode: StoppingFile(file, "w")
    checkpoint_io.AtomicCheckpointIO().save_checkpoint({"epoch": 2, "w": torch.zeros(4096)}, path)
""")


@pytest.mark.parametrize("stop_at", [0, 4096, 10**9])  # nothing, part, all of it written (not yet renamed)
def test_a_kill_at_any_moment_of_a_write_leaves_the_old_checkpoint(tmp_path, stop_at):
    path = tmp_path / "last.ckpt"
    writer = subprocess.Popen([sys.executable, "-c", WRITER, str(path), str(stop_at)], stdout=subprocess.PIPE, text=True)
    try:
        assert writer.stdout.readline().strip() == "stopped"  # an event, not a sleep: the write is under way
        os.kill(writer.pid, signal.SIGKILL)
    finally:
        writer.wait(timeout=60)
    assert read_torch_file(path, "checkpoint")["epoch"] == 1
    leftovers = [p.name for p in tmp_path.iterdir() if p != path]
    assert leftovers and all(name.startswith(".last.ckpt.tmp-") for name in leftovers)  # removed by the next write
    AtomicCheckpointIO().save_checkpoint({"epoch": 3}, path)
    assert [p.name for p in tmp_path.iterdir()] == ["last.ckpt"] and read_torch_file(path, "checkpoint")["epoch"] == 3


def test_a_resume_falls_back_to_the_newest_readable_checkpoint_and_says_so(tmp_path, caplog):
    folder = tmp_path / "checkpoints"
    folder.mkdir()
    assert resume_point(folder) is None
    io = AtomicCheckpointIO()
    for k, name in ((1, "epoch000-val_loss0.5.ckpt"), (2, "epoch001-val_loss0.4.ckpt"), (2, "last.ckpt")):
        io.save_checkpoint(_checkpoint(k), folder / name)
        os.utime(folder / name, (k, k))
    assert resume_point(folder) == folder / "last.ckpt"
    (folder / "last.ckpt").write_bytes((folder / "last.ckpt").read_bytes()[:100])
    with caplog.at_level("WARNING", logger="duvio.training.fit"):
        assert resume_point(folder) == folder / "epoch001-val_loss0.4.ckpt"
    assert "last.ckpt: not a readable checkpoint" in caplog.text and "resuming from" in caplog.text
    for name in ("epoch000-val_loss0.5.ckpt", "epoch001-val_loss0.4.ckpt"):
        (folder / name).write_bytes(b"")
    with pytest.raises(DataFormatError, match="no other checkpoint in .* is readable"):
        resume_point(folder)
