"""The code fingerprint: which simulator made a result.

Runs are deterministic in (scenario, seed) *for given code*: a run key hashes the scenario and seed only,
so a store resumed, or a row reused, after the code changed would silently mix results of two simulators.
Every result therefore carries :func:`code_fingerprint` — the installed version plus a hash of the
package's own source files — and the sweep refuses rows whose fingerprint differs unless told otherwise
(``netswarm sweep --other-code``).

The hash covers every ``.py`` file of the ``netswarm`` package, by relative path and content, so an edit
anywhere in the simulator (a comment included: cheap to be strict, costly to be wrong) gives a new
fingerprint, and two checkouts of the same commit give the same one wherever they are installed. The
installed plug-in distributions (:mod:`netswarm.plugins`), by name and version, follow it.
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

from netswarm.plugins import installed_plugins
from netswarm.version import __version__

__all__ = ["code_fingerprint", "source_digest"]

PACKAGE_ROOT = Path(__file__).resolve().parent


def source_digest(root: Path = PACKAGE_ROOT, length: int = 12) -> str:
    """A hex digest of every ``.py`` file under ``root`` (relative path and bytes, in path order)."""
    h = hashlib.sha256()
    for f in sorted(root.rglob("*.py"), key=lambda p: p.relative_to(root).as_posix()):
        h.update(f.relative_to(root).as_posix().encode())
        h.update(b"\0")
        h.update(f.read_bytes())
        h.update(b"\0")
    return h.hexdigest()[:length]


@functools.cache
def code_fingerprint() -> str:
    """``netswarm <version> src <digest>`` for the code this process runs, followed by
    ``; plugins <dist> <version>, ...`` when plug-in distributions are installed (computed once)."""
    plugins = installed_plugins()
    tail = f"; plugins {', '.join(plugins)}" if plugins else ""
    return f"netswarm {__version__} src {source_digest()}{tail}"
