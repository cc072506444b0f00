"""Named random streams: one ``SeedSequence`` per run, one independent stream per component.

Determinism rule: a scenario plus a seed gives the same run bit for bit. Every random draw in netswarm
comes from a :class:`numpy.random.Generator` obtained here; nothing uses the global ``random`` or
``np.random`` state. Streams are keyed by *name* (``"radio.loss"``, ``"hello.phase"``) rather than by
creation order, so adding a new consumer never shifts the numbers another component sees.
"""

from __future__ import annotations

import zlib

import numpy as np

__all__ = ["Streams"]


def _name_key(name: str) -> int:
    # crc32 is stable across processes and Python versions, unlike hash(str).
    return zlib.crc32(name.encode("utf-8"))


class Streams:
    """Factory of named, independent generators derived from one run seed."""

    def __init__(self, seed: int) -> None:
        if seed < 0:
            raise ValueError(f"seed: must be >= 0, got {seed}")
        self.seed = seed

    def sequence(self, name: str, index: int | None = None) -> np.random.SeedSequence:
        key: tuple[int, ...] = (_name_key(name),) if index is None else (_name_key(name), index)
        return np.random.SeedSequence(self.seed, spawn_key=key)

    def generator(self, name: str, index: int | None = None) -> np.random.Generator:
        """The generator for component ``name`` (and robot ``index``, for per-robot streams)."""
        return np.random.Generator(np.random.PCG64(self.sequence(name, index)))
