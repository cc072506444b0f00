"""Neighbour tables of netswarm.protocol.neighbours: receive/flush, sequence numbers, expiry, views."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from netswarm.protocol.neighbours import NeighbourTables
from netswarm.radio.packets import Hello, Role


def _hello(sender: int, seq: int, t: float = 0.0, pos: tuple[float, float, float] = (0.0, 0.0, 0.0),
           role: int = Role.LEADERLESS, hop: int = -1, arrived: bool = False) -> Hello:
    return Hello(sender, seq, t, *pos, role, hop, arrived)


def _rx(*robots: int) -> np.ndarray:
    return np.array(robots, dtype=np.int64)


def _rows(tables: NeighbourTables) -> dict[tuple[int, int], dict]:
    v = tables.view()
    return {
        (int(v.owner[k]), int(v.neighbour[k])): {
            "pos": tuple(v.position[k].tolist()), "heard": float(v.heard_at_s[k]),
            "sent": float(v.sent_at_s[k]), "seq": int(v.seq[k]), "role": int(v.role[k]),
            "hop": int(v.hop_index[k]), "arrived": bool(v.arrived[k]),
        }
        for k in range(v.size)
    }


# ------------------------------------------------------------------------------------ receive/flush
def test_receive_is_queued_until_flush() -> None:
    t = NeighbourTables(4, timeout_s=3.0)
    t.receive(1.0, _hello(0, 0, pos=(1, 2, 3)), _rx(1, 2))
    assert t.pending == 1
    assert t.view().size == 0
    t.flush()
    assert t.pending == 0
    assert t.view().size == 2


def test_flush_adds_entry_owned_by_receiver_for_sender_with_hello_position() -> None:
    t = NeighbourTables(4, timeout_s=3.0)
    t.receive(1.25, _hello(0, 7, t=1.2, pos=(10.0, -5.0, 2.5), role=Role.LEADER, hop=0, arrived=True),
              _rx(1, 3))
    changes = t.flush()
    assert sorted(changes.added.tolist()) == [1 * 4 + 0, 3 * 4 + 0]
    assert changes.refreshed == 0
    assert changes.stale_dropped == 0
    rows = _rows(t)
    assert set(rows) == {(1, 0), (3, 0)}
    for key in rows:
        assert rows[key] == {"pos": (10.0, -5.0, 2.5), "heard": 1.25, "sent": 1.2, "seq": 7,
                             "role": int(Role.LEADER), "hop": 0, "arrived": True}


def test_flush_of_empty_inbox_changes_nothing() -> None:
    t = NeighbourTables(3, timeout_s=3.0)
    changes = t.flush()
    assert changes.added.shape == (0,)
    assert (changes.refreshed, changes.stale_dropped) == (0, 0)


def test_newer_seq_refreshes_position_and_heard_time() -> None:
    t = NeighbourTables(3, timeout_s=3.0)
    t.receive(1.0, _hello(2, 0, t=1.0, pos=(1, 1, 0)), _rx(0))
    t.flush()
    t.receive(2.0, _hello(2, 1, t=2.0, pos=(5, 6, 0)), _rx(0))
    changes = t.flush()
    assert changes.added.shape == (0,)
    assert changes.refreshed == 1
    assert changes.stale_dropped == 0
    row = _rows(t)[(0, 2)]
    assert row["pos"] == (5.0, 6.0, 0.0)
    assert row["seq"] == 1
    assert row["heard"] == 2.0


def test_older_reordered_seq_is_dropped_and_counted_stale() -> None:
    t = NeighbourTables(3, timeout_s=3.0)
    t.receive(1.0, _hello(2, 5, t=1.0, pos=(9, 9, 0)), _rx(0))
    t.flush()
    t.receive(1.5, _hello(2, 4, t=0.5, pos=(1, 1, 0)), _rx(0))  # overtaken on the way
    changes = t.flush()
    assert changes.stale_dropped == 1
    assert changes.refreshed == 0
    row = _rows(t)[(0, 2)]
    assert row["pos"] == (9.0, 9.0, 0.0)
    assert row["seq"] == 5
    assert row["heard"] == 1.0


def test_reordering_within_one_flush_keeps_the_newest_seq() -> None:
    t = NeighbourTables(3, timeout_s=3.0)
    t.receive(1.0, _hello(1, 3, pos=(3, 0, 0)), _rx(0))
    t.receive(1.1, _hello(1, 5, pos=(5, 0, 0)), _rx(0))
    t.receive(1.2, _hello(1, 4, pos=(4, 0, 0)), _rx(0))  # late
    changes = t.flush()
    assert changes.added.tolist() == [0 * 3 + 1]
    # Every arrival is accounted for exactly once: it added, refreshed, or was dropped.
    assert changes.added.shape[0] + changes.refreshed + changes.stale_dropped == 3
    assert changes.stale_dropped >= 1  # at least the late seq 4
    row = _rows(t)[(0, 1)]
    assert row["seq"] == 5
    assert row["pos"] == (5.0, 0.0, 0.0)
    assert row["heard"] == 1.1


def test_duplicate_seq_is_stale() -> None:
    t = NeighbourTables(2, timeout_s=3.0)
    t.receive(1.0, _hello(1, 2, pos=(1, 0, 0)), _rx(0))
    t.flush()
    t.receive(1.5, _hello(1, 2, pos=(7, 0, 0)), _rx(0))
    assert t.flush().stale_dropped == 1
    assert _rows(t)[(0, 1)]["pos"] == (1.0, 0.0, 0.0)


def test_duplicates_in_one_flush_keep_the_earliest_arrival() -> None:
    # Copies of one HELLO in the same flush repeat a sort key (the flush's stable-sort path); among
    # many, an unstable sort would not keep arrival order.
    t = NeighbourTables(3, timeout_s=100.0)
    for k in range(64):
        t.receive(1.0 + 0.01 * k, _hello(1, 2, pos=(1, 0, 0)), _rx(0, 2))
    changes = t.flush()
    assert changes.stale_dropped == 2 * 63
    assert sorted(changes.added.tolist()) == [0 * 3 + 1, 2 * 3 + 1]
    rows = _rows(t)
    assert rows[(0, 1)]["heard"] == 1.0
    assert rows[(2, 1)]["heard"] == 1.0


def test_tables_of_different_owners_are_independent() -> None:
    t = NeighbourTables(3, timeout_s=3.0)
    t.receive(1.0, _hello(0, 4, pos=(4, 0, 0)), _rx(1, 2))
    t.flush()
    # Robot 1 hears an older HELLO (stale for it); robot 2 was not a receiver of it at all.
    t.receive(2.0, _hello(0, 3, pos=(3, 0, 0)), _rx(1))
    t.receive(2.0, _hello(0, 6, pos=(6, 0, 0)), _rx(2))
    changes = t.flush()
    assert (changes.refreshed, changes.stale_dropped) == (1, 1)
    rows = _rows(t)
    assert rows[(1, 0)]["seq"] == 4
    assert rows[(2, 0)]["seq"] == 6


# ------------------------------------------------------------------------------------------- expiry
def test_expire_removes_entries_not_heard_for_more_than_timeout() -> None:
    t = NeighbourTables(4, timeout_s=3.0)
    t.receive(1.0, _hello(0, 0), _rx(1))
    t.receive(2.0, _hello(2, 0), _rx(1))
    t.receive(2.5, _hello(3, 0), _rx(0))
    t.flush()
    assert t.expire(4.0).expired.shape == (0,)  # exactly timeout after 1.0: still in
    changes = t.expire(5.2)
    assert changes.expired.tolist() == [1 * 4 + 0, 1 * 4 + 2]
    np.testing.assert_allclose(changes.expired_at_s, [4.0, 5.0])
    assert set(_rows(t)) == {(0, 3)}
    changes = t.expire(100.0)
    assert changes.expired.tolist() == [0 * 4 + 3]
    np.testing.assert_allclose(changes.expired_at_s, [5.5])
    assert t.view().size == 0


def test_expired_entries_are_reported_in_order_of_lapse_time() -> None:
    t = NeighbourTables(5, timeout_s=1.0)
    for sender, heard in [(1, 3.0), (2, 1.0), (3, 2.0), (4, 0.5)]:
        t.receive(heard, _hello(sender, 0), _rx(0))
    t.flush()
    changes = t.expire(10.0)
    np.testing.assert_allclose(changes.expired_at_s, [1.5, 2.0, 3.0, 4.0])
    assert changes.expired.tolist() == [4, 2, 3, 1]


def test_refresh_postpones_expiry() -> None:
    t = NeighbourTables(2, timeout_s=2.0)
    t.receive(1.0, _hello(1, 0), _rx(0))
    t.flush()
    t.receive(2.5, _hello(1, 1), _rx(0))
    t.flush()
    assert t.expire(4.0).expired.shape == (0,)
    assert t.expire(4.6).expired_at_s.tolist() == [4.5]


def test_stale_hello_does_not_postpone_expiry() -> None:
    t = NeighbourTables(2, timeout_s=2.0)
    t.receive(1.0, _hello(1, 5), _rx(0))
    t.flush()
    t.receive(2.5, _hello(1, 4), _rx(0))
    t.flush()
    assert t.expire(3.1).expired_at_s.tolist() == [3.0]


def test_entry_readded_after_expiry_accepts_any_seq_again() -> None:
    t = NeighbourTables(2, timeout_s=1.0)
    t.receive(0.0, _hello(1, 50, pos=(50, 0, 0)), _rx(0))
    t.flush()
    t.expire(5.0)
    # The sender rebooted (or wrapped): a fresh entry must not compare against the forgotten seq 50.
    t.receive(5.0, _hello(1, 0, pos=(0, 1, 0)), _rx(0))
    changes = t.flush()
    assert changes.added.tolist() == [1]
    assert _rows(t)[(0, 1)] == {"pos": (0.0, 1.0, 0.0), "heard": 5.0, "sent": 0.0, "seq": 0,
                                "role": 0, "hop": -1, "arrived": False}


# --------------------------------------------------------------------------------------------- view
def test_view_is_sorted_by_owner_then_neighbour() -> None:
    n = 6
    t = NeighbourTables(n, timeout_s=5.0)
    rng = np.random.default_rng(3)
    for sender in rng.permutation(n).tolist():
        receivers = [r for r in rng.permutation(n).tolist() if r != sender][:3]
        t.receive(1.0, _hello(sender, 0), _rx(*receivers))
    t.flush()
    v = t.view()
    keys = list(zip(v.owner.tolist(), v.neighbour.tolist(), strict=True))
    assert keys == sorted(keys)
    assert len(set(keys)) == len(keys) == 3 * n
    np.testing.assert_array_equal(v.keys(n), v.owner * n + v.neighbour)


def test_slot_reuse_after_expiry_still_gives_correct_views() -> None:
    n = 5
    t = NeighbourTables(n, timeout_s=1.0, capacity=4)
    # Fill: 0 hears 1, 2, 3, 4 (slots 0..3).
    for s in (1, 2, 3, 4):
        t.receive(0.0, _hello(s, 0, pos=(s, 0, 0)), _rx(0))
    t.flush()
    # Keep 0<-4 fresh, let the others lapse, so their slots go back to the free list.
    t.receive(1.5, _hello(4, 1, pos=(40, 0, 0)), _rx(0))
    t.flush()
    assert sorted(t.expire(1.6).expired.tolist()) == [1, 2, 3]
    # New entries, in an order unrelated to the freed slots, reuse them.
    t.receive(2.0, _hello(0, 3, pos=(100, 0, 0)), _rx(4, 2))
    t.receive(2.0, _hello(3, 9, pos=(33, 0, 0)), _rx(1))
    t.flush()
    rows = _rows(t)
    assert list(rows) == [(0, 4), (1, 3), (2, 0), (4, 0)]
    assert rows[(0, 4)]["pos"] == (40.0, 0.0, 0.0) and rows[(0, 4)]["seq"] == 1
    assert rows[(1, 3)]["pos"] == (33.0, 0.0, 0.0) and rows[(1, 3)]["seq"] == 9
    assert rows[(2, 0)]["pos"] == (100.0, 0.0, 0.0) and rows[(2, 0)]["heard"] == 2.0
    assert rows[(4, 0)]["pos"] == (100.0, 0.0, 0.0) and rows[(4, 0)]["seq"] == 3


def test_slot_reuse_matches_a_fresh_table_given_the_same_live_history() -> None:
    rng = np.random.default_rng(17)
    n = 6
    reused = NeighbourTables(n, timeout_s=1.0, capacity=2)
    seq = [0] * n
    for step in range(60):
        now = 0.25 * step
        for s in rng.choice(n, size=2, replace=False).tolist():
            receivers = [r for r in range(n) if r != s and rng.random() < 0.5]
            reused.receive(now, _hello(s, seq[s], t=now, pos=(s, step, 0)), _rx(*receivers))
            seq[s] += 1
        reused.flush()
        reused.expire(now)
    # Build the expected state directly: the last HELLO per (owner, neighbour) heard within timeout.
    rng = np.random.default_rng(17)
    last: dict[tuple[int, int], tuple[float, int, int]] = {}
    seq = [0] * n
    final_now = 0.25 * 59
    for step in range(60):
        now = 0.25 * step
        for s in rng.choice(n, size=2, replace=False).tolist():
            for r in [r for r in range(n) if r != s and rng.random() < 0.5]:
                prev = last.get((r, s))
                if prev is not None and now - prev[0] > 1.0:
                    prev = None
                last[(r, s)] = (now, seq[s], step)
            seq[s] += 1
        last = {k: v for k, v in last.items() if now - v[0] <= 1.0}
    rows = _rows(reused)
    assert set(rows) == set(last)
    for key, (heard, q, step) in last.items():
        assert rows[key]["heard"] == heard
        assert rows[key]["seq"] == q
        assert rows[key]["pos"] == (float(key[1]), float(step), 0.0)
        assert final_now - heard <= 1.0


def test_drop_owner_clears_only_that_robots_table() -> None:
    t = NeighbourTables(4, timeout_s=5.0)
    t.receive(1.0, _hello(0, 0), _rx(1, 2, 3))
    t.receive(1.0, _hello(1, 0), _rx(0, 2))
    t.receive(1.0, _hello(2, 0), _rx(1))
    t.flush()
    t.drop_owner(1)
    assert set(_rows(t)) == {(0, 1), (2, 0), (2, 1), (3, 0)}
    # Robot 1's old entries are gone for good: new HELLOs start fresh entries.
    t.receive(2.0, _hello(0, 1), _rx(1))
    changes = t.flush()
    assert changes.added.tolist() == [1 * 4 + 0]
    assert (1, 0) in _rows(t)
    assert (1, 2) not in _rows(t)


def test_capacity_grows_beyond_initial_capacity_without_losing_entries() -> None:
    n = 12
    t = NeighbourTables(n, timeout_s=10.0, capacity=3)
    expected = {}
    for s in range(n):
        receivers = [r for r in range(n) if r != s]
        t.receive(float(s), _hello(s, s, pos=(s, 2 * s, 3 * s)), _rx(*receivers))
        if s % 4 == 3:  # flush in several rounds so growth happens between and within flushes
            t.flush()
        for r in receivers:
            expected[(r, s)] = (float(s), 2.0 * s, 3.0 * s)
    t.flush()
    rows = _rows(t)
    assert len(rows) == n * (n - 1)
    assert {k: v["pos"] for k, v in rows.items()} == expected
    assert all(rows[(r, s)]["seq"] == s and rows[(r, s)]["heard"] == float(s) for r, s in rows)
    # After growth, refreshes still go to the right rows.
    t.receive(20.0, _hello(5, 100, pos=(-1, -1, -1)), _rx(0))
    assert t.flush().refreshed == 1
    assert _rows(t)[(0, 5)]["pos"] == (-1.0, -1.0, -1.0)
    assert _rows(t)[(1, 5)]["pos"] == (5.0, 10.0, 15.0)


@pytest.mark.parametrize("capacity", [1, 2, 5])
def test_growth_inside_a_single_flush_keeps_seq_comparisons_right(capacity: int) -> None:
    # Growth reallocates the slot arrays mid-flush; seq comparisons and writes must survive it.
    t = NeighbourTables(8, timeout_s=10.0, capacity=capacity)
    t.receive(1.0, _hello(0, 5, pos=(5, 0, 0)), _rx(1))
    t.receive(1.0, _hello(2, 0), _rx(*range(3, 8)))  # forces growth
    t.receive(1.0, _hello(0, 4, pos=(4, 0, 0)), _rx(1))  # stale vs seq 5
    t.receive(1.0, _hello(0, 6, pos=(6, 0, 0)), _rx(1))  # newer
    changes = t.flush()
    assert sorted(changes.added.tolist()) == [1 * 8 + 0, *(r * 8 + 2 for r in range(3, 8))]
    assert changes.added.shape[0] + changes.refreshed + changes.stale_dropped == 8
    assert changes.stale_dropped >= 1
    assert _rows(t)[(1, 0)]["pos"] == (6.0, 0.0, 0.0)
    assert _rows(t)[(1, 0)]["seq"] == 6
    assert t.view().size == 6


@st.composite
def _arrivals(draw: st.DrawFn) -> tuple[int, list[tuple[float, int, int, list[int]]]]:
    """A stream of arrivals in time order; each sender's seqs are unique but may arrive reordered."""
    n = draw(st.integers(min_value=2, max_value=5))
    k = draw(st.integers(min_value=1, max_value=25))
    out = []
    t = 0.0
    used: set[tuple[int, int]] = set()
    for _ in range(k):
        t += draw(st.floats(min_value=0.0, max_value=0.5, allow_nan=False))
        s = draw(st.integers(min_value=0, max_value=n - 1))
        q = draw(st.integers(min_value=0, max_value=30).filter(lambda q, s=s: (s, q) not in used))
        used.add((s, q))
        # The medium never delivers a HELLO to nobody, so every arrival has at least one receiver.
        receivers = draw(st.lists(st.sampled_from([r for r in range(n) if r != s]), min_size=1, unique=True))
        out.append((t, s, q, receivers))
    return n, out


@settings(max_examples=100, deadline=None)
@given(_arrivals())
def test_property_one_flush_equals_applying_each_hello_as_it_lands(case) -> None:
    n, arrivals = case
    batched = NeighbourTables(n, timeout_s=100.0, capacity=2)
    eager = NeighbourTables(n, timeout_s=100.0, capacity=2)
    for t, s, q, receivers in arrivals:
        hello = _hello(s, q, t=t, pos=(s, q, t))
        batched.receive(t, hello, _rx(*receivers))
        eager.receive(t, hello, _rx(*receivers))
        eager.flush()
    batched.flush()
    assert _rows(batched) == _rows(eager)


def test_a_hello_carries_its_senders_velocity_into_the_table() -> None:
    tables = NeighbourTables(3, timeout_s=3.5)
    tables.receive(1.0, Hello(0, 0, 0.9, 10.0, 0.0, 0.0, vx_mps=4.0, vy_mps=-2.0), np.array([1]))
    tables.flush()
    np.testing.assert_array_equal(tables.view().velocity, [[4.0, -2.0, 0.0]])


def test_dead_reckoning_moves_each_entry_on_by_its_velocity_times_its_age() -> None:
    tables = NeighbourTables(3, timeout_s=3.5)
    tables.receive(1.0, Hello(0, 0, 0.5, 10.0, 0.0, 0.0, vx_mps=4.0), np.array([1]))
    tables.receive(1.2, Hello(2, 0, 1.0, 0.0, 5.0, 0.0, vy_mps=-3.0), np.array([1]))
    tables.flush()
    view = tables.view().dead_reckoned(2.0)
    # Ages run from the send time (latency included): 1.5 s and 1.0 s.
    np.testing.assert_allclose(view.position, [[16.0, 0.0, 0.0], [0.0, 2.0, 0.0]])
    np.testing.assert_array_equal(tables.view().position, [[10.0, 0.0, 0.0], [0.0, 5.0, 0.0]])
