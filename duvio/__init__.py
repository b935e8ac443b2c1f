"""duvio: learning-based visual-inertial odometry in extreme underwater conditions."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("duvio")  # one source: pyproject.toml
except PackageNotFoundError:  # the sources on sys.path without an install
    __version__ = "0+unknown"
