"""The project's error types, atomic file writes (a reader sees the old file or the complete new
one) and the one way torch files are read (never running code from them)."""

from __future__ import annotations

import os
import pickle
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import torch


class DataFormatError(ValueError):
    """A dataset file is missing or malformed; the message names the file and the place."""


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    return True


def remove_dead_temporaries(folder: Path, name_glob: str) -> list[Path]:
    """Deletes the temporary files :func:`atomic_path` left for targets matching ``name_glob`` when
    their writer was killed (its process is gone); returns them."""
    removed = []
    for tmp in folder.glob(f".{name_glob}.tmp-*"):
        pid = tmp.name.rsplit("-", 1)[-1]
        if pid.isdigit() and not _alive(int(pid)):
            tmp.unlink(missing_ok=True)
            removed.append(tmp)
    return removed


@contextmanager
def atomic_path(path: str | os.PathLike) -> Iterator[Path]:
    """Yields a temporary path beside ``path``; moves it onto ``path`` only if the block succeeds.

    The temporary name carries the writer's process id, so what a killed writer left behind is
    deleted by the next write of the same file.
    """
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    remove_dead_temporaries(target.parent, target.name)
    tmp = target.with_name(f".{target.name}.tmp-{os.getpid()}")
    try:
        yield tmp
        os.replace(tmp, target)
    finally:
        tmp.unlink(missing_ok=True)


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    """Writes ``text`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def write_bytes_atomic(path: str | os.PathLike, data: bytes) -> None:
    """Writes ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)


def read_torch_file(path: str | os.PathLike, what: str) -> Any:
    """Loads a checkpoint or weights file with ``weights_only=True``, whatever the environment says.

    Args:
        path: the file.
        what: what it should be (``checkpoint``, ``backbone weights``...), for the messages.

    Raises:
        FileNotFoundError: no such file.
        DataFormatError: an empty, truncated or non-torch file, or one whose pickle holds code.
    """
    path = Path(path).expanduser()
    if not path.is_file():
        raise FileNotFoundError(f"{path}: {what} not found")
    if path.stat().st_size == 0:
        raise DataFormatError(f"{path}: empty file, not a {what}")
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as err:
        reason = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise DataFormatError(f"{path}: refused as a {what}: it is not plain tensors and containers ({reason})") from err
    except Exception as err:  # noqa: BLE001 - whatever a foreign file makes torch raise, the file is the cause
        reason = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise DataFormatError(f"{path}: not a readable {what} (truncated, or not a torch file: {reason})") from err
