"""Console commands: bad input is reported as one line and exit status 1; a bug keeps its traceback."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager

USER_ERRORS = (ValueError, FileNotFoundError)
"""What bad input raises: a missing or malformed file (``DataFormatError`` is a ``ValueError``), a wrong
value or an unknown name. Anything else (``KeyError``, ``RuntimeError`` such as out of memory) is a bug
or a machine problem and keeps its traceback."""


@contextmanager
def user_errors(prog: str) -> Iterator[None]:
    """Turns :data:`USER_ERRORS` into ``prog: error: ...`` on stderr and exit status 1, without a traceback."""
    try:
        yield
    except USER_ERRORS as err:
        sys.exit(f"{prog}: error: {err}")
