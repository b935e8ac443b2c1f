"""Console commands. Each Hydra command reports bad input as one line and exit status 1."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager

from duvio.data.aqualoc import DataFormatError

USER_ERRORS = (DataFormatError, FileNotFoundError, ValueError, KeyError, RuntimeError)
"""What bad input raises (a missing or malformed file, a wrong value, an unknown name)."""


@contextmanager
def user_errors(prog: str) -> Iterator[None]:
    """Turns :data:`USER_ERRORS` into ``prog: error: ...`` and exit status 1, without a traceback."""
    try:
        yield
    except USER_ERRORS as err:
        sys.exit(f"{prog}: error: {err}")
