"""Switch netswarm.compiled's twins on for every call, or off, inside a ``with`` block."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from netswarm import compiled


@contextmanager
def twins(on: bool) -> Iterator[None]:
    """``on``: every call uses its compiled twin; off: the numpy reference everywhere."""
    saved = compiled.ENABLED
    compiled.ENABLED = on
    try:
        yield
    finally:
        compiled.ENABLED = saved
