"""objnav: semantic object navigation built around logs."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("objnav")
except PackageNotFoundError:  # running from a source tree that was not installed
    __version__ = "0.0.0"

__all__ = ["__version__"]
