"""The project's error types, atomic file writes (a reader sees the old file or the complete new
one), disk-space checks, the run-dir lock, and the one way torch files are read (never running
code from them)."""

from __future__ import annotations

import errno
import fcntl
import importlib
import logging
import os
import pickle
import shutil
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import torch

log = logging.getLogger(__name__)

DISK_ERRNOS = (errno.ENOSPC, errno.EDQUOT, errno.EACCES, errno.EPERM, errno.EROFS)
"""What a full disk, a quota or missing permissions raise: reported by commands in one line."""


class DataFormatError(ValueError):
    """A dataset file is missing or malformed; the message names the file and the place."""


class RunDirBusy(ValueError):
    """Another live command holds the run dir's lock."""


class MissingExtra(ImportError):
    """An optional dependency group is not installed; the message names the ``pip install`` that adds it."""


def require_extra(module: str, extra: str, what: str):
    """Imports ``module`` of the optional ``extra``.

    Raises:
        MissingExtra: naming ``what`` needs it and the install command.
    """
    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingExtra(f"{what} needs the '{extra}' extra ({module} is not installed): pip install 'duvio[{extra}]'") from None


def require_space(folder: Path, needed: int, what: str) -> None:
    """Fails before any writing when ``folder``'s file system has less than ``needed`` bytes free.

    Raises:
        OSError: ``ENOSPC``, naming the folder, the space needed and the space free.
    """
    folder.mkdir(parents=True, exist_ok=True)
    free = shutil.disk_usage(folder).free
    if free < needed:
        raise OSError(errno.ENOSPC, f"No space left on device: {what} needs {needed / 2**20:.1f} MiB, "
                      f"{free / 2**20:.1f} MiB free", str(folder))


def reserve(path: Path, size: int) -> None:
    """Allocates ``size`` bytes of ``path`` on disk now, so that writing through a memory map of it can
    never meet a full disk (which kills the process with SIGBUS instead of raising).

    Raises:
        OSError: ``ENOSPC`` naming the file.
    """
    fd = os.open(path, os.O_RDWR)
    try:
        os.posix_fallocate(fd, 0, size)
    except OSError as err:
        raise OSError(err.errno, f"{os.strerror(err.errno)}: reserving {size / 2**20:.1f} MiB", str(path)) from None
    finally:
        os.close(fd)


def describe_os_error(err: OSError) -> str:
    """``PATH: reason`` for a disk or permission error (no errno prefix, no repr)."""
    where = err.filename if err.filename is not None else "?"
    return f"{where}: {err.strerror or err}"


@contextmanager
def run_dir_lock(run_dir: Path, command: str) -> Iterator[None]:
    """Holds an exclusive lock on ``run_dir/.duvio.lock`` (pid and command inside) for the block.

    A lock whose holder died is released by the kernel; its file, still naming the dead process, is
    taken over with a warning.

    Raises:
        RunDirBusy: a live process holds the lock (named in the message).
    """
    run_dir.mkdir(parents=True, exist_ok=True)
    path = run_dir / ".duvio.lock"
    handle = open(path, "a+")
    try:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip() or "unknown"
            raise RunDirBusy(f"{run_dir}: in use by another run ({holder}); choose another hydra.run.dir") from None
        handle.seek(0)
        earlier = handle.read().strip()
        if earlier:
            log.warning(f"{path}: taking over the lock of a process that is gone ({earlier})")
        handle.seek(0)
        handle.truncate()
        handle.write(f"pid {os.getpid()}: {command} {' '.join(sys.argv[1:])}".strip() + "\n")
        handle.flush()
        try:
            yield
        finally:
            handle.seek(0)
            handle.truncate()
            handle.flush()
    finally:
        handle.close()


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
