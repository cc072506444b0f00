"""Switch netswarm.jit's compiled twins on for every call, or off, inside a ``with`` block."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

from netswarm import jit


@contextmanager
def twins(on: bool) -> Iterator[None]:
    """``on``: every call uses its twin, however small its arrays; off: the numpy reference everywhere."""
    saved = jit.ENABLED, jit.MIN_SIZE, jit.MIN_SIZE_LOADED, jit.MIN_WORK
    jit.ENABLED, jit.MIN_SIZE, jit.MIN_SIZE_LOADED, jit.MIN_WORK = on, 0, 0, 0
    try:
        yield
    finally:
        jit.ENABLED, jit.MIN_SIZE, jit.MIN_SIZE_LOADED, jit.MIN_WORK = saved
