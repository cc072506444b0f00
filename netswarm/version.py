"""netswarm's version, read from the installed package's metadata: ``pyproject.toml`` is its one source.

A module of its own so that every module can name the version without importing the package root (whose
public names import the simulator).
"""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

__all__ = ["__version__"]

try:
    __version__ = version("netswarm")
except PackageNotFoundError:  # a source tree on sys.path that was never installed
    __version__ = "0+unknown"
