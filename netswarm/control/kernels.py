"""Compiled twins of the control round's per-edge maths (netswarm.compiled): eqs. (2)-(3) per edge, the
sums of eq. (4) by owner, and Table II's Avr(i)/SD(i), and the table rows' relative positions they all
start from.

Each twin repeats its numpy reference operation for operation (``control.forces.edge_pair_forces``,
``control.forces.sum_by_owner``, ``control.adaptive.neighbour_distance_stats``). The module's public
functions call the twin where it is built and enabled and the reference otherwise
(``netswarm.compiled``), so callers never choose. The references stay the definition;
tests/test_control_kernels.py holds the twins to them bit for bit.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from netswarm.compiled import Twin
from netswarm.config import AttractionLaw
from netswarm.control import adaptive, forces

__all__ = ["edge_forces", "neighbour_distance_stats", "relative_positions", "relative_positions_numpy",
           "sum_by_owner"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


def relative_positions_numpy(position: FloatArray, believed: FloatArray, owner: IntArray) -> FloatArray:
    """Each table row's neighbour position relative to its owner's believed position."""
    return position - believed[owner]


_relative_positions = Twin("relative_positions")
_edge_forces = Twin("edge_forces")
_sum_by_owner = Twin("sum_by_owner")
_distance_stats = Twin("distance_stats")


def relative_positions(position: FloatArray, believed: FloatArray, owner: IntArray) -> FloatArray:
    """:func:`relative_positions_numpy`."""
    if not Twin.use():
        return relative_positions_numpy(position, believed, owner)
    return _relative_positions(position, believed, owner)


def edge_forces(diff: FloatArray, dist: FloatArray, *, desired_m: float, range_m: float,
                repulsion_m3: float, law: AttractionLaw,
                spring_gain: float | None = None) -> tuple[FloatArray, FloatArray]:
    """``forces.edge_pair_forces``."""
    if not Twin.use():
        return forces.edge_pair_forces(diff, dist, desired_m=desired_m, range_m=range_m,
                                       repulsion_m3=repulsion_m3, law=law, spring_gain=spring_gain)
    spring = law is not AttractionLaw.PAPER
    gain = forces.spring_gain_for(desired_m, range_m, spring_gain) if spring else 0.0
    floor_r = forces.repulsion_floor(desired_m, repulsion_m3)
    return _edge_forces(diff, dist, desired_m, repulsion_m3, floor_r, spring, gain)


def sum_by_owner(owner: IntArray, vectors: FloatArray, n_robots: int) -> FloatArray:
    """``forces.sum_by_owner``."""
    if not Twin.use():
        return forces.sum_by_owner(owner, vectors, n_robots)
    return _sum_by_owner(owner, vectors, n_robots)


def neighbour_distance_stats(owner: IntArray, distance_m: FloatArray,
                             n_robots: int) -> tuple[FloatArray, FloatArray, IntArray]:
    """``adaptive.neighbour_distance_stats``."""
    if not Twin.use():
        return adaptive.neighbour_distance_stats(owner, distance_m, n_robots)
    return _distance_stats(owner, distance_m, n_robots)
