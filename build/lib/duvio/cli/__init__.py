"""Console commands: bad input is reported as one line and exit status 1; a bug keeps its traceback."""

from __future__ import annotations

import logging
import sys
from collections.abc import Iterator
from contextlib import contextmanager

import torch

log = logging.getLogger(__name__)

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


def resolve_device(name: str) -> torch.device:
    """``auto`` -> ``cuda`` when available, else ``cpu``; any other name as given."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)


def recorded_frames(frames: dict | None, image_size: list[int] | None, source: str) -> dict:
    """Data overrides that prepare frames as the checkpoint ``source`` was trained (``frames``), or at
    ``image_size`` when given (logged, since the network then sees frames it never trained on)."""
    if image_size is not None:
        log.warning(f"evaluating at {list(image_size)} instead of the size {source} records ({frames})")
        return {"image_size": list(image_size), "cache_size": list(image_size)}
    return dict(frames) if frames else {}
