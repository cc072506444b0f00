"""Where a command writes: one rule for every output path, checked before any work starts, and the atomic,
umask-honouring write of a result file.

The rule (``--out``, ``--mcap``, ``--store``, ``--export``): the parent directory must exist — it is never
created, so a typo does not silently make ``/nonexistent/dir`` — and be a directory this process can create
files in; a file output must not be an existing directory, a directory output not an existing file.
``--out`` itself may be missing: it is one directory, created when the result is written. A path that
breaks the rule is a one-line :class:`~netswarm.config.ScenarioError` (exit status 2), raised before the
scenario runs or the cluster starts.

:func:`write_atomic` writes via a temporary file in the same directory and an atomic rename, so a failed
or interrupted write never leaves a partial file, and gives the file the permissions any new file gets
(``0666`` less the umask; ``mkstemp`` alone would make it ``0600``).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO

from netswarm.config import ScenarioError

__all__ = ["check_output_dir", "check_output_file", "new_file_mode", "replace_atomic", "write_atomic"]


def _probe(directory: Path, option: str) -> None:
    """Whether a file can be created in ``directory`` (an existing directory): try it, leave nothing."""
    try:
        fd, tmp = tempfile.mkstemp(prefix=".netswarm-probe.", dir=directory)
    except OSError as err:
        raise ScenarioError(f"{option}: cannot create files in {directory} ({err.strerror or err})") from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(tmp)


def _check_parent(path: Path, option: str) -> None:
    parent = path.parent
    if not parent.exists():
        raise ScenarioError(f"{option}: directory {parent} does not exist (it is not created)")
    if not parent.is_dir():
        raise ScenarioError(f"{option}: {parent} is not a directory")
    _probe(parent, option)


def check_output_file(path: Path, option: str) -> None:
    """Refuse a file output ``path`` that breaks the rule (see the module docstring)."""
    if path.is_dir():
        raise ScenarioError(f"{option}: {path} is a directory (give a file name)")
    if path.exists() and not path.is_file():
        raise ScenarioError(f"{option}: {path} exists and is not a regular file")
    _check_parent(path, option)


def check_output_dir(path: Path, option: str) -> None:
    """Refuse a directory output ``path`` that breaks the rule; an existing directory must take files."""
    if path.is_dir():
        _probe(path, option)
        return
    if path.exists():
        raise ScenarioError(f"{option}: {path} exists and is not a directory")
    _check_parent(path, option)


def new_file_mode() -> int:
    """The permissions a newly created file gets under the current umask."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def write_atomic(path: Path, write: Callable[[IO[str]], None], *, newline: str | None = None) -> None:
    """Write text to ``path`` (whose directory exists) through ``write(fh)``, atomically."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, new_file_mode())
        with os.fdopen(fd, "w", encoding="utf-8", newline=newline) as fh:
            write(fh)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def replace_atomic(path: Path, produce: Callable[[Path], None]) -> None:
    """Have ``produce(tmp)`` write a file (e.g. a library that wants a path, such as a Parquet writer) at a
    temporary name beside ``path``, then rename it onto ``path``: readers see the old file or the whole new
    one, and a failure leaves no partial file."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        produce(Path(tmp))
        os.chmod(tmp, new_file_mode())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
