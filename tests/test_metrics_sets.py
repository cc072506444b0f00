"""metrics.sets: the per-round set comparisons, compiled twins against their numpy references."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from netswarm.metrics import sets


def _graph(seed: int, n: int, n_links: int) -> tuple[np.ndarray, np.ndarray]:
    """A random undirected graph as directed pairs sorted by sender, then receiver (the medium's order)."""
    rng = np.random.default_rng(seed)
    i = rng.integers(0, n, n_links)
    j = rng.integers(0, n, n_links)
    keep = i != j
    keys = np.unique(np.concatenate((i[keep] * n + j[keep], j[keep] * n + i[keep])))
    return keys // n, keys % n


@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 60), n_links=st.integers(0, 120),
       dead=st.floats(0.0, 0.5))
def test_component_minima_twin_labels_every_robot_as_the_reference_does(seed: int, n: int, n_links: int,
                                                                         dead: float) -> None:
    src, dst = _graph(seed, n, n_links)
    nodes = np.random.default_rng(seed + 1).uniform(size=n) >= dead
    want = sets.component_minima_numpy(n, src, dst, nodes)
    assert np.array_equal(sets._component_minima(n, src, dst, nodes), want)


def test_component_minima_gives_each_component_its_smallest_id() -> None:
    # Two components {0, 3, 5} and {1, 4}; 2 is alone; 6 is not a node, so 5-6 does not join 6.
    src, dst = _graph(0, 1, 0)
    pairs = [(0, 3), (3, 5), (4, 1), (5, 6)]
    keys = np.unique([a * 7 + b for a, b in pairs] + [b * 7 + a for a, b in pairs])
    src, dst = keys // 7, keys % 7
    nodes = np.array([True] * 6 + [False])
    assert sets._component_minima(7, src, dst, nodes).tolist() == [0, 1, 2, 0, 1, 0, 6]
    assert sets.component_minima_numpy(7, src, dst, nodes).tolist() == [0, 1, 2, 0, 1, 0, 6]


@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 30), size=st.integers(0, 200))
def test_changed_owners_and_present_counts_match_the_reference(seed: int, n: int, size: int) -> None:
    rng = np.random.default_rng(seed)
    prev = np.unique(rng.integers(0, n * n, size))
    cur = np.unique(np.concatenate((prev[rng.uniform(size=prev.shape[0]) < 0.7],
                                    rng.integers(0, n * n, size // 3))))
    assert np.array_equal(sets._changed_owners(prev, cur, n), sets.changed_owners_numpy(prev, cur, n))
    assert sets._count_present(prev, cur) == sets.count_present_numpy(prev, cur)


def test_changed_owners_names_each_robot_whose_neighbour_set_changed_once() -> None:
    n = 10
    prev = np.array([0 * n + 1, 0 * n + 2, 3 * n + 4, 7 * n + 8])
    cur = np.array([0 * n + 1, 3 * n + 4, 3 * n + 5, 3 * n + 6, 7 * n + 8])
    # Robot 0 lost neighbour 2; robot 3 gained 5 and 6 (named once); robot 7 is unchanged.
    assert sets.changed_owners(prev, cur, n).tolist() == [0, 3]
    assert sets._changed_owners(prev, cur, n).tolist() == [0, 3]
    assert sets._count_present(prev, cur) == sets.count_present(prev, cur) == 3


@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 30), size=st.integers(0, 200))
def test_entry_offsets_twin_gives_the_true_offsets_numpy_gives(seed: int, n: int, size: int) -> None:
    rng = np.random.default_rng(seed)
    position = rng.normal(0.0, 500.0, (n, 3))
    keys = np.unique(rng.integers(0, n * n, size))
    got = sets._entry_offsets(position, keys, n)
    assert np.array_equal(got, sets.entry_offsets_numpy(position, keys, n))
    assert np.array_equal(got, position[keys // n] - position[keys % n])


def test_graph_memo_recomputes_only_when_the_links_or_the_live_set_change() -> None:
    calls: list[int] = []
    memo: sets.GraphMemo[int] = sets.GraphMemo()
    src, dst = np.array([0, 1]), np.array([1, 0])
    alive = np.ones(3, dtype=bool)

    def compute() -> int:
        calls.append(1)
        return len(calls)

    assert memo.get(src, dst, alive, compute) == 1
    assert memo.get(src.copy(), dst.copy(), alive.copy(), compute) == 1  # equal arrays: kept
    alive[2] = False  # the live set changes in place: the memo holds its own copy
    assert memo.get(src, dst, alive, compute) == 2
    assert memo.get(np.array([0, 2]), np.array([2, 0]), alive, compute) == 3
