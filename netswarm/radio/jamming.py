"""Jammed regions: places where the medium delivers nothing (a fault netswarm adds; issue #6).

A jammer drowns every receiver near it: a reception fails when the *receiver* is inside an active region
at send time, whoever sent the packet. Regions are spheres in 3-D and vertical cylinders in 2-D (the
swarm's plane), each active in a window of the travel clock. Pure numpy; the medium asks, per
broadcast, which of its in-range receivers are jammed.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from netswarm.config import JammedRegionConfig

__all__ = ["JammedRegions"]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


class JammedRegions:
    """The scenario's jammed regions; ``clock()`` gives the travel-clock time (NaN before travel)."""

    def __init__(self, regions: Sequence[JammedRegionConfig], *, dims: int,
                 clock: Callable[[], float]) -> None:
        self.centres = np.array([r.centre for r in regions], dtype=float).reshape(-1, 3)
        self.radii_m = np.array([r.radius_m for r in regions], dtype=float)
        self.start_s = np.array([r.start_s for r in regions], dtype=float)
        self.end_s = np.array([np.inf if r.end_s is None else r.end_s for r in regions], dtype=float)
        # In 2-D a region is a vertical cylinder: height does not matter.
        self._axes = 3 if dims == 3 else 2
        self._clock = clock

    def __bool__(self) -> bool:
        return bool(self.radii_m.shape[0])

    def active(self, t_s: float) -> BoolArray:
        """Which regions jam at travel-clock time ``t_s`` (none before travel starts)."""
        return (self.start_s <= t_s) & (t_s < self.end_s)

    def jammed(self, positions: FloatArray) -> BoolArray:
        """For each receiver position (rows), whether an active region covers it now."""
        on = self.active(self._clock())
        out = np.zeros(positions.shape[0], dtype=bool)
        if not on.any():
            return out
        k = self._axes
        d = positions[:, None, :k] - self.centres[None, on, :k]
        out |= (np.einsum("ijk,ijk->ij", d, d) <= self.radii_m[on] ** 2).any(axis=1)
        return out
