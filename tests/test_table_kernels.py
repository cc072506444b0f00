"""protocol.table_kernels: the flush's compiled twins against their numpy references, and a whole
table driven through both."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from netswarm.protocol import table_kernels as tk
from netswarm.protocol.neighbours import NeighbourTables
from netswarm.radio.packets import HELLO_WIDTH
from tests.twins import twins


@given(seed=st.integers(0, 2**32 - 1), n_index=st.integers(0, 80), n_keys=st.integers(0, 80))
def test_lookup_twin_places_and_finds_keys_as_searchsorted_does(seed: int, n_index: int, n_keys: int) -> None:
    rng = np.random.default_rng(seed)
    index = np.unique(rng.integers(0, 200, n_index))
    keys = np.unique(np.concatenate((rng.choice(index, min(n_keys, index.shape[0]), replace=False)
                                     if index.shape[0] else np.zeros(0, np.int64),
                                     rng.integers(0, 220, n_keys))))
    got, want = tk._lookup(index, keys), tk.lookup_numpy(index, keys)
    assert np.array_equal(got[0], want[0]) and np.array_equal(got[1], want[1])


@given(seed=st.integers(0, 2**32 - 1), m=st.integers(1, 30), k=st.integers(0, 30))
def test_store_rows_twin_writes_the_slots_numpy_writes(seed: int, m: int, k: int) -> None:
    rng = np.random.default_rng(seed)
    fields = rng.normal(0.0, 100.0, (m, HELLO_WIDTH))
    int_cols = np.array([1, 6, 7])
    float_cols = np.array([2, 3, 4, 5])
    int_fields = np.trunc(fields[:, int_cols]).astype(np.int64)
    arrival = rng.uniform(0.0, 10.0, m)
    slots = rng.permutation(40)[:k]
    rows = rng.integers(0, m, k)
    stores = [(np.zeros((40, 4)), np.full((40, 3), -1, dtype=np.int64), np.zeros(40)) for _ in range(2)]
    tk._store_rows(*stores[0], slots, rows, fields, int_fields, arrival, float_cols)
    tk.store_rows_numpy(*stores[1], slots, rows, fields, int_fields, arrival, float_cols)
    assert all(np.array_equal(a, b) for a, b in zip(stores[0], stores[1], strict=True))


@given(seed=st.integers(0, 2**32 - 1))
def test_tables_flushed_through_the_twins_hold_what_numpy_flushes_hold(seed: int) -> None:
    """Five flushes of random HELLOs (reordered, duplicated, new and known links) and an expiry: the
    same views and the same change reports on both paths."""
    rng = np.random.default_rng(seed)
    n = 12
    tables = NeighbourTables(n, timeout_s=2.5, capacity=16), NeighbourTables(n, timeout_s=2.5, capacity=16)
    for step in range(5):
        m = int(rng.integers(1, 20))
        rows = rng.normal(0.0, 50.0, (m, HELLO_WIDTH))
        rows[:, 0] = rng.integers(0, n, m)  # sender
        rows[:, 1] = rng.integers(0, 6 + 3 * step, m)  # seq: repeats and reorderings
        counts = rng.integers(0, 4, m)
        receivers = rng.integers(0, n, int(counts.sum()))
        arrival = step + rng.uniform(0.0, 1.0, m)
        reports = []
        for on, table in zip((True, False), tables, strict=True):
            table.receive_rows(arrival, rows, counts, receivers)
            with twins(on):
                reports.append((table.flush(), table.expire(step + 0.5)))
        assert repr(reports[0]) == repr(reports[1])
        views = [t.view() for t in tables]
        for name in ("owner", "neighbour", "position", "heard_at_s", "seq", "hop_index", "stretch_m"):
            assert np.array_equal(getattr(views[0], name), getattr(views[1], name)), name


@given(seed=st.integers(0, 2**32 - 1), m=st.integers(1, 30))
def test_expand_arrivals_twin_spreads_hellos_over_receivers_as_numpy_does(seed: int, m: int) -> None:
    rng = np.random.default_rng(seed)
    fields = rng.uniform(0.0, 40.0, (m, HELLO_WIDTH))
    counts = rng.integers(0, 5, m)
    receivers = rng.integers(0, 40, int(counts.sum()))
    args = (fields, counts, receivers, 40, np.array([1, 6, 9]), 0, 1 << 24)
    got, want = tk._expand_arrivals(*args), tk.expand_arrivals_numpy(*args)
    assert all(np.array_equal(g, w) for g, w in zip(got, want, strict=True))
