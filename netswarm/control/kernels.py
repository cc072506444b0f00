"""Compiled twins of the control round's per-edge maths (netswarm.jit): eqs. (2)-(3) per edge, the sums
of eq. (4) by owner, and Table II's Avr(i)/SD(i), and the table rows' relative positions they all start from.

Each twin repeats its numpy reference operation for operation (``control.forces.edge_pair_forces``,
``control.forces.sum_by_owner``, ``control.adaptive.neighbour_distance_stats``). The module's public
functions call the twin on large arrays and the reference otherwise (``netswarm.jit``), so callers never
choose. The references stay the definition; tests/test_control_kernels.py holds the twins to them bit
for bit.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from netswarm.config import AttractionLaw
from netswarm.control import adaptive, forces
from netswarm.jit import Twin

__all__ = ["edge_forces", "neighbour_distance_stats", "relative_positions", "relative_positions_numpy",
           "sum_by_owner"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


def relative_positions_numpy(position: FloatArray, believed: FloatArray, owner: IntArray) -> FloatArray:
    """Each table row's neighbour position relative to its owner's believed position."""
    return position - believed[owner]


def _relative_positions_loop(position: FloatArray, believed: FloatArray, owner: IntArray) -> FloatArray:
    diff = np.empty((owner.shape[0], 3))
    for e in range(owner.shape[0]):
        o = owner[e]
        for k in range(3):
            diff[e, k] = position[e, k] - believed[o, k]
    return diff


def _edge_forces_loop(diff: FloatArray, dist: FloatArray, desired_m: float, repulsion_m3: float,
                      floor_r: float, spring: bool, gain: float) -> tuple[FloatArray, FloatArray]:
    e_count = dist.shape[0]
    f_a = np.empty((e_count, 3))
    f_r = np.empty((e_count, 3))
    for e in range(e_count):
        d = dist[e]
        safe = d if d > 0.0 else 1.0
        # np.maximum(safe, 1e-3), NaN included: a NaN stays NaN.
        held = 1e-3 if safe < 1e-3 else safe
        if d > desired_m:
            mag_a = gain * (d - desired_m) if spring else d
            mag_r = 0.0
        else:
            mag_a = 0.0
            mag_r = repulsion_m3 / (held * held) - floor_r if d > 0.0 else 0.0
        for k in range(3):
            u = diff[e, k] / safe
            f_a[e, k] = u * mag_a
            f_r[e, k] = -u * mag_r
    return f_a, f_r


def _sum_by_owner_loop(owner: IntArray, vectors: FloatArray, n_robots: int) -> FloatArray:
    out = np.zeros((n_robots, 3))
    for e in range(owner.shape[0]):  # bincount's order: edge by edge, from 0.0
        o = owner[e]
        for k in range(3):
            out[o, k] += vectors[e, k]
    return out


def _distance_stats_loop(owner: IntArray, distance_m: FloatArray,
                         n_robots: int) -> tuple[FloatArray, FloatArray, IntArray]:
    count = np.zeros(n_robots, dtype=np.int64)
    s1 = np.zeros(n_robots)
    s2 = np.zeros(n_robots)
    for e in range(owner.shape[0]):
        o = owner[e]
        d = distance_m[e]
        count[o] += 1
        s1[o] += d
        s2[o] += d * d
    mean = np.full(n_robots, np.nan)
    sd = np.full(n_robots, np.nan)
    for i in range(n_robots):
        c = count[i]
        if c > 0:
            mean[i] = s1[i] / c
        if c > 1:
            m = mean[i]
            v = s2[i] - c * m * m
            sd[i] = np.sqrt((v if not v < 0.0 else 0.0) / (c - 1))
    return mean, sd, count


_relative_positions = Twin(_relative_positions_loop)
_edge_forces = Twin(_edge_forces_loop)
_sum_by_owner = Twin(_sum_by_owner_loop)
_distance_stats = Twin(_distance_stats_loop)


def relative_positions(position: FloatArray, believed: FloatArray, owner: IntArray) -> FloatArray:
    """:func:`relative_positions_numpy`."""
    if not Twin.use(owner.shape[0]):
        return relative_positions_numpy(position, believed, owner)
    return _relative_positions(position, believed, owner)


def edge_forces(diff: FloatArray, dist: FloatArray, *, desired_m: float, range_m: float,
                repulsion_m3: float, law: AttractionLaw,
                spring_gain: float | None = None) -> tuple[FloatArray, FloatArray]:
    """``forces.edge_pair_forces``."""
    if not Twin.use(dist.shape[0]):
        return forces.edge_pair_forces(diff, dist, desired_m=desired_m, range_m=range_m,
                                       repulsion_m3=repulsion_m3, law=law, spring_gain=spring_gain)
    spring = law is not AttractionLaw.PAPER
    gain = forces.spring_gain_for(desired_m, range_m, spring_gain) if spring else 0.0
    floor_r = forces.repulsion_floor(desired_m, repulsion_m3)
    return _edge_forces(diff, dist, float(desired_m), float(repulsion_m3), float(floor_r), spring,
                        float(gain))


def sum_by_owner(owner: IntArray, vectors: FloatArray, n_robots: int) -> FloatArray:
    """``forces.sum_by_owner``."""
    if not Twin.use(owner.shape[0]):
        return forces.sum_by_owner(owner, vectors, n_robots)
    return _sum_by_owner(owner, vectors, n_robots)


def neighbour_distance_stats(owner: IntArray, distance_m: FloatArray,
                             n_robots: int) -> tuple[FloatArray, FloatArray, IntArray]:
    """``adaptive.neighbour_distance_stats``."""
    if not Twin.use(owner.shape[0]):
        return adaptive.neighbour_distance_stats(owner, distance_m, n_robots)
    return _distance_stats(owner, distance_m, n_robots)
