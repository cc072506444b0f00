"""The comparisons of tables and true links the metrics make every control round, with their compiled
twins (netswarm.compiled; C in netswarm/kernels_c/metrics.c).

* :func:`component_minima`: each robot's smallest connected id in the true Rc-graph (connected fraction,
  "ever split", member loss);
* :func:`changed_owners`: the robots whose neighbour set differs from the last round's (eq. (9)'s u_j^i);
* :func:`count_present`: how many true links a table holds (the table's missing-link fraction);
* :func:`entry_offsets`: where each table entry's robot truly is, relative to the table's owner (the
  entries out of range);
* :class:`GraphMemo`: a value worked out from the true graph, kept while the graph stays the same.

The first three are integer results and the last subtractions, so a twin equals its numpy reference
exactly by construction (``component_minima``'s is a union-find whose root is always the smallest id of
its set, the label the reference's propagation converges to); the references (``*_numpy``) stay the
definition and tests/test_metrics_sets.py compares the two.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Generic, TypeVar

import numpy as np
from numpy.typing import NDArray

from netswarm.compiled import Twin

__all__ = ["GraphMemo", "changed_owners", "changed_owners_numpy", "component_minima",
           "component_minima_numpy", "count_present", "count_present_numpy", "entry_offsets",
           "entry_offsets_numpy"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]
T = TypeVar("T")


class GraphMemo(Generic[T]):
    """A value derived from the true graph (links ``src``/``dst`` of the live set ``alive``), kept for
    the rounds the graph stays the same: a stable topology is the usual case, so connectivity and true
    hop distances need not be searched again every round. The links are kept by reference and ``alive``
    copied: a round's links are never changed in place once handed to the metrics, while the live set
    is."""

    def __init__(self) -> None:
        self._last: tuple[IntArray, IntArray, BoolArray, T] | None = None

    def get(self, src: IntArray, dst: IntArray, alive: BoolArray, compute: Callable[[], T]) -> T:
        """Last round's value if the graph is unchanged, else ``compute()`` (and it is kept)."""
        last = self._last
        if last is not None and np.array_equal(last[0], src) and np.array_equal(last[1], dst) and \
                np.array_equal(last[2], alive):
            return last[3]
        value = compute()
        self._last = (src, dst, alive.copy(), value)
        return value


def component_minima_numpy(n: int, src: IntArray, dst: IntArray, nodes: BoolArray) -> IntArray:
    """For every robot, the smallest id in its connected component (edges (src, dst), src sorted).

    Min-label propagation with pointer jumping, all in numpy: each round a node takes the smallest label
    among itself and its neighbours (a segmented ``minimum.reduceat`` over the sender-sorted edge list),
    then jumps to its label's label. Robots outside ``nodes`` are singletons.
    """
    if not nodes.all():
        keep = nodes[src] & nodes[dst]
        src, dst = src[keep], dst[keep]
    labels = np.arange(n, dtype=np.int64)
    if src.shape[0]:
        starts = np.flatnonzero(np.concatenate(([True], src[1:] != src[:-1])))
        heads = src[starts]
        while True:
            new = labels.copy()
            new[heads] = np.minimum(labels[heads], np.minimum.reduceat(labels[dst], starts))
            new = new[new]
            if np.array_equal(new, labels):
                break
            labels = new
    return labels


def changed_owners_numpy(prev_keys: IntArray, keys: IntArray, n: int) -> IntArray:
    """Owners (sorted, unique) with a key (``owner * n + neighbour``; both lists sorted and unique) in
    one list and not the other."""
    changed = np.setxor1d(prev_keys, keys, assume_unique=True)
    return np.unique(changed // n)


def count_present_numpy(sorted_keys: IntArray, query: IntArray) -> int:
    """How many of ``query`` (sorted) are in ``sorted_keys`` (sorted, unique)."""
    pos = np.searchsorted(sorted_keys, query)
    found = pos < sorted_keys.shape[0]
    found[found] = sorted_keys[pos[found]] == query[found]
    return int(np.count_nonzero(found))


def entry_offsets_numpy(position: FloatArray, keys: IntArray, n: int) -> FloatArray:
    """True position of each entry's neighbour minus its owner's (keys ``owner * n + neighbour``)."""
    owner, neighbour = keys // n, keys % n
    return position.take(owner, axis=0) - position.take(neighbour, axis=0)


_component_minima = Twin("component_minima")
_entry_offsets = Twin("entry_offsets")
_changed_owners = Twin("changed_owners")
_count_present = Twin("count_present")


def component_minima(n: int, src: IntArray, dst: IntArray, nodes: BoolArray) -> IntArray:
    """:func:`component_minima_numpy` (or its compiled twin)."""
    if not Twin.use():
        return component_minima_numpy(n, src, dst, nodes)
    return _component_minima(n, src, dst, nodes)


def changed_owners(prev_keys: IntArray, keys: IntArray, n: int) -> IntArray:
    """:func:`changed_owners_numpy` (or its compiled twin)."""
    if not Twin.use():
        return changed_owners_numpy(prev_keys, keys, n)
    return _changed_owners(prev_keys, keys, n)


def count_present(sorted_keys: IntArray, query: IntArray) -> int:
    """:func:`count_present_numpy` (or its compiled twin)."""
    if not Twin.use():
        return count_present_numpy(sorted_keys, query)
    return _count_present(sorted_keys, query)


def entry_offsets(position: FloatArray, keys: IntArray, n: int) -> FloatArray:
    """:func:`entry_offsets_numpy` (or its compiled twin)."""
    if not Twin.use():
        return entry_offsets_numpy(position, keys, n)
    return _entry_offsets(position, keys, n)
