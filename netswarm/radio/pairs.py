"""Who may hear whom during one control period: the medium's spatial index (after ARGoS's medium).

Between control steps every robot moves in a straight line (the integrator holds its velocity for one
period), so the squared distance of a pair at offset tau into the period is the quadratic
``a + 2 b tau + c tau^2`` of its relative position and velocity. Once per control step the medium lists
every pair that could come within range during the period (Rc plus twice the largest possible
displacement) with those coefficients; a broadcast then only evaluates its sender's short candidate list.
Below 65 robots every pair is tested (cheaper than a k-d tree there); above, a k-d tree finds them.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from netswarm.compiled import Twin

__all__ = ["PairIndex", "PairSet", "candidate_pairs"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class PairSet:
    """Directed candidate pairs for one control period, grouped by sender (CSR layout).

    ``dst[indptr[s]:indptr[s+1]]`` are the robots that may come within range of ``s``; ``a, b, c`` are
    the coefficients of their squared distance ``a + 2 b tau + c tau^2``.
    """

    t0_s: float
    indptr: IntArray
    src: IntArray
    dst: IntArray
    a: FloatArray
    b: FloatArray
    c: FloatArray

    def true_pairs(self, range_m: float) -> tuple[IntArray, IntArray, FloatArray]:
        """Directed pairs within range at ``t0_s`` and their distances."""
        m = self.a <= range_m * range_m
        return self.src[m], self.dst[m], np.sqrt(self.a[m])


def candidate_pairs(pos: FloatArray, vel: FloatArray, t0_s: float, radius_m: float) -> PairSet:
    """All directed pairs within ``radius_m`` at ``t0_s`` (squared distance ``a <= radius_m**2``), with
    their relative-motion coefficients, sorted by sender, then receiver."""
    n = pos.shape[0]
    if n < 2:
        return _empty(n, t0_s)
    if n <= _BRUTE_FORCE_MAX_N:
        return _candidate_pairs_all(pos, vel, t0_s, radius_m)
    i, j = _tree_pairs(pos, radius_m)
    src, dst, und = _directed(i, j, n)
    return _coefficients(pos, vel, t0_s, radius_m, i, j, src, dst, und, n)


def _empty(n: int, t0_s: float) -> PairSet:
    empty_i = np.zeros(0, dtype=np.int64)
    empty_f = np.zeros(0)
    return PairSet(t0_s, np.zeros(n + 1, dtype=np.int64), empty_i, empty_i, empty_f, empty_f, empty_f)


def _tree_pairs(pos: FloatArray, radius_m: float) -> tuple[IntArray, IntArray]:
    """Unordered pairs (i < j) a k-d tree finds within a hair more than ``radius_m`` (the exact test on
    ``a`` decides, so the tree's own rounding at the boundary never does)."""
    und = cKDTree(pos).query_pairs(radius_m * (1.0 + 1e-9) + 1e-9, output_type="ndarray").astype(np.int64)
    return und[:, 0], und[:, 1]


def _directed(i: IntArray, j: IntArray, n: int) -> tuple[IntArray, IntArray, IntArray]:
    """Both directions of the unordered pairs (i, j), sorted by sender then receiver, and the unordered
    pair each came from."""
    src = np.concatenate((i, j))
    dst = np.concatenate((j, i))
    order = np.argsort(src * n + dst)  # deterministic: by sender, then receiver id (keys are unique)
    und = np.concatenate((np.arange(i.shape[0]), np.arange(i.shape[0])))
    return src.take(order), dst.take(order), und.take(order)


def _coefficients(pos: FloatArray, vel: FloatArray, t0_s: float, radius_m: float, i: IntArray,
                  j: IntArray, src: IntArray, dst: IntArray, und: IntArray, n: int) -> PairSet:
    """The PairSet of the directed pairs (src, dst) — from unordered pairs (i, j) via ``und`` — that are
    within ``radius_m`` at ``t0_s``."""
    # a, b, c are symmetric in the pair (both differences flip sign), so compute them once per
    # unordered pair; ndarray.take is several times faster than fancy indexing for row gathers (and the
    # method skips np.take's dispatch wrapper, a microsecond a call at paper scale).
    twin = Twin.use()
    if twin:
        dp, dv = _differences(pos, vel, i, j)
    else:
        dp = pos.take(j, axis=0) - pos.take(i, axis=0)
        dv = vel.take(j, axis=0) - vel.take(i, axis=0)
    a_u = np.einsum("ij,ij->i", dp, dp)
    b_u = np.einsum("ij,ij->i", dp, dv)
    c_u = np.einsum("ij,ij->i", dv, dv)
    if twin:
        indptr, src, dst, a, b, c = _within(a_u, b_u, c_u, radius_m * radius_m, und, src, dst, n)
        return PairSet(t0_s, indptr, src, dst, a, b, c)
    keep = np.flatnonzero((a_u <= radius_m * radius_m).take(und))
    u = und.take(keep)
    src, dst = src.take(keep), dst.take(keep)
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(src, minlength=n), out=indptr[1:])
    return PairSet(t0_s, indptr, src, dst, a_u.take(u), b_u.take(u), c_u.take(u))


# Compiled twins (netswarm.compiled) of _coefficients' gathers and selection; the squared
# norms between them stay numpy's einsum on both paths.
_differences = Twin("differences")
_within = Twin("within")


class PairIndex:
    """:func:`candidate_pairs` kept from step to step with a skin (a Verlet list, as molecular dynamics
    keeps its neighbour lists): the k-d tree lists the pairs within ``radius_m + skin_m`` and is rebuilt
    only once some robot has moved ``skin_m / 2`` from where it was at the last build — until then no
    pair outside the list can have come within ``radius_m``. Each step filters the list with the exact
    test, so the result is :func:`candidate_pairs`' own, pair for pair and bit for bit."""

    def __init__(self, radius_m: float, skin_m: float) -> None:
        self.radius_m = radius_m
        self.skin_m = skin_m
        self._ref: FloatArray | None = None
        self._i = self._j = self._src = self._dst = self._und = np.zeros(0, dtype=np.int64)
        self.rebuilds = 0

    def pairs(self, pos: FloatArray, vel: FloatArray, t0_s: float) -> PairSet:
        n = pos.shape[0]
        if n <= _BRUTE_FORCE_MAX_N:
            return candidate_pairs(pos, vel, t0_s, self.radius_m)
        ref = self._ref
        if ref is None or ref.shape != pos.shape or \
                2.0 * float(np.sqrt(np.einsum("ij,ij->i", pos - ref, pos - ref).max())) > self.skin_m:
            self._i, self._j = _tree_pairs(pos, self.radius_m + self.skin_m)
            self._src, self._dst, self._und = _directed(self._i, self._j, n)
            self._ref = pos.copy()
            self.rebuilds += 1
        return _coefficients(pos, vel, t0_s, self.radius_m, self._i, self._j, self._src, self._dst,
                             self._und, n)


_BRUTE_FORCE_MAX_N = 64
"""Up to this many robots, testing all N(N-1) directed pairs beats building a k-d tree (measured)."""


@lru_cache(maxsize=8)
def _all_directed_pairs(n: int) -> tuple[IntArray, IntArray]:
    src, dst = np.nonzero(~np.eye(n, dtype=bool))  # row-major: sorted by sender, then receiver
    return src.astype(np.int64), dst.astype(np.int64)


def _candidate_pairs_all(pos: FloatArray, vel: FloatArray, t0_s: float, radius_m: float) -> PairSet:
    """:func:`candidate_pairs` by testing every directed pair; same pairs, same coefficients."""
    n = pos.shape[0]
    src, dst = _all_directed_pairs(n)
    dp = pos.take(dst, axis=0) - pos.take(src, axis=0)
    a = np.einsum("ij,ij->i", dp, dp)
    keep = np.flatnonzero(a <= radius_m * radius_m)
    src, dst, dp, a = src.take(keep), dst.take(keep), dp.take(keep, axis=0), a.take(keep)
    dv = vel.take(dst, axis=0) - vel.take(src, axis=0)
    b = np.einsum("ij,ij->i", dp, dv)
    c = np.einsum("ij,ij->i", dv, dv)
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(src, minlength=n), out=indptr[1:])
    return PairSet(t0_s, indptr, src, dst, a, b, c)
