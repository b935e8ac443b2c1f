"""Faults a user meets: untrusted or damaged files, data duvio must not write into, divergence."""

import os

import pytest
import torch

from duvio.errors import DataFormatError, read_torch_file

from .conftest import run_cli


class _Payload:
    """A pickle that runs code when loaded without ``weights_only``."""

    def __init__(self, marker: str) -> None:
        self.marker = marker

    def __reduce__(self):
        return (os.mkdir, (self.marker,))


def test_torch_files_are_read_without_running_their_code_whatever_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("TORCH_FORCE_NO_WEIGHTS_ONLY_LOAD", "1")
    marker = tmp_path / "pwned"
    malicious = tmp_path / "malicious.ckpt"
    torch.save({"state_dict": {}, "hyper_parameters": _Payload(str(marker))}, malicious)
    with pytest.raises(DataFormatError, match=r"malicious.ckpt: refused as a checkpoint"):
        read_torch_file(malicious, "checkpoint")
    assert not marker.exists()


def test_empty_truncated_and_foreign_files_are_one_line_errors(tmp_path):
    good = tmp_path / "good.ckpt"
    torch.save({"state_dict": {"w": torch.ones(1000)}}, good)
    assert torch.equal(read_torch_file(good, "checkpoint")["state_dict"]["w"], torch.ones(1000))
    empty, truncated, text = tmp_path / "empty.ckpt", tmp_path / "truncated.ckpt", tmp_path / "notes.ckpt"
    empty.write_bytes(b"")
    truncated.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    text.write_text("these are my notes\n")
    with pytest.raises(DataFormatError, match=r"empty.ckpt: empty file, not a checkpoint"):
        read_torch_file(empty, "checkpoint")
    for path in (truncated, text):
        with pytest.raises(DataFormatError, match=rf"{path.name}: not a readable checkpoint \(truncated, or not a torch file"):
            read_torch_file(path, "checkpoint")
    with pytest.raises(FileNotFoundError, match="missing.ckpt: checkpoint not found"):
        read_torch_file(tmp_path / "missing.ckpt", "checkpoint")


def test_eval_on_an_empty_checkpoint_says_so_in_one_line(tmp_path):
    (tmp_path / "empty.ckpt").write_bytes(b"")
    result = run_cli("duvio-eval", f"ckpt_path={tmp_path / 'empty.ckpt'}", f"hydra.run.dir={tmp_path / 'eval'}", cwd=tmp_path, ok=False)
    assert result.returncode == 1
    assert result.stderr.strip().splitlines()[-1] == f"duvio-eval: error: {tmp_path / 'empty.ckpt'}: empty file, not a checkpoint"
    assert "Traceback" not in result.stderr
