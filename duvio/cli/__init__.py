"""Console commands: bad input is reported as one line and exit status 1; a bug keeps its traceback."""

from __future__ import annotations

import argparse
import functools
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager, nullcontext
from pathlib import Path

from hydra.core.hydra_config import HydraConfig
from lightning.pytorch.utilities import rank_zero_only

from duvio import __version__
from duvio.errors import DISK_ERRNOS, MissingExtra, describe_os_error, run_dir_lock

USER_ERRORS = (ValueError, FileNotFoundError, MissingExtra)
"""What bad input raises: a missing or malformed file (``DataFormatError`` is a ``ValueError``), a wrong
value, an unknown name, or a missing optional extra. Anything else (``KeyError``, ``RuntimeError`` such as out of memory) is a bug
or a machine problem and keeps its traceback."""


@contextmanager
def user_errors(prog: str) -> Iterator[None]:
    """Turns :data:`USER_ERRORS`, a full disk and a refused permission (:data:`duvio.errors.DISK_ERRNOS`)
    into ``prog: error: ...`` on stderr and exit status 1, without a traceback."""
    try:
        yield
    except USER_ERRORS as err:
        sys.exit(f"{prog}: error: {err}")
    except OSError as err:
        if err.errno not in DISK_ERRNOS:
            raise
        sys.exit(f"{prog}: error: {describe_os_error(err)}")


@contextmanager
def hydra_run_dir(prog: str) -> Iterator[Path]:
    """The Hydra run dir of a command, locked for the whole run by the main process (a second command
    into it fails naming the holder; DDP's other ranks share it), with :func:`user_errors` around it."""
    with user_errors(prog):
        run_dir = Path(HydraConfig.get().runtime.output_dir)
        with run_dir_lock(run_dir, prog) if rank_zero_only.rank == 0 else nullcontext():
            yield run_dir


def command_parser(prog: str, description: str | None, **kwargs) -> argparse.ArgumentParser:
    """The argument parser of a tool command, with ``--version``."""
    parser = argparse.ArgumentParser(prog=prog, description=description, **kwargs)
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    return parser


def hydra_command(prog: str) -> Callable[[Callable], Callable]:
    """Gives a Hydra app ``--version`` (Hydra itself would take it for an override)."""

    def wrap(app: Callable) -> Callable:
        @functools.wraps(app)
        def main(*args, **kwargs):
            if sys.argv[1:] == ["--version"]:
                print(f"{prog} {__version__}")
                return 0
            return app(*args, **kwargs)

        return main

    return wrap
