"""Tests for netswarm.protocol.roster: heartbeats and the leader's fix gossiped hop by hop, exactly as
the HELLOs carried them."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from netswarm.protocol.neighbours import TableView
from netswarm.protocol.roster import Roster


def _rows(owner, neighbour, sent_s, step, position=None) -> TableView:
    k = len(owner)
    return TableView(
        owner=np.asarray(owner, dtype=np.int64), neighbour=np.asarray(neighbour, dtype=np.int64),
        position=np.zeros((k, 3)) if position is None else np.asarray(position, dtype=float).reshape(k, 3),
        heard_at_s=np.asarray(sent_s, dtype=float), sent_at_s=np.asarray(sent_s, dtype=float),
        seq=np.zeros(k, dtype=np.int64), role=np.zeros(k, dtype=np.int64),
        hop_index=np.zeros(k, dtype=np.int64), arrived=np.zeros(k, dtype=bool),
        advert_step=np.asarray(step, dtype=np.int64))


def _positions(n: int) -> np.ndarray:
    return np.arange(3 * n, dtype=float).reshape(n, 3)


def test_a_robot_hears_of_a_member_two_hops_away_one_round_after_its_neighbour_did():
    # A chain 0 - 1 - 2, leader 0. Round 1: 1 hears 2's HELLO (sent at 0.5 s, before any round).
    roster = Roster(3, leader=0, horizon_steps=10)
    roster.update(_rows([1], [2], [0.5], [-1]), now_s=1.0, step=1, believed=_positions(3))
    assert roster.heard_s[1, 2] == 0.5
    assert roster.heard_s[0, 2] == -math.inf  # 0 has heard nothing yet
    # Round 2: 0 hears 1's HELLO of step 1, which carries 1's roster: 2 was alive at 0.5 s.
    roster.update(_rows([0], [1], [1.2], [1]), now_s=2.0, step=2, believed=_positions(3))
    assert roster.heard_s[0, 1] == 1.2
    assert roster.heard_s[0, 2] == 0.5


def test_a_hello_carries_the_roster_of_the_round_it_was_sent_from_not_a_fresher_one():
    roster = Roster(3, leader=0, horizon_steps=10)
    roster.update(_rows([], [], [], []), now_s=1.0, step=1, believed=_positions(3))
    # Round 2: robot 1 hears 2 (sent at 1.5 s); robot 0 hears 1's HELLO of step 1, sent before that.
    roster.update(_rows([0, 1], [1, 2], [1.1, 1.5], [1, 1]), now_s=2.0, step=2, believed=_positions(3))
    assert roster.heard_s[1, 2] == 1.5
    assert roster.heard_s[0, 2] == -math.inf


def test_the_leaders_fix_travels_down_the_chain_and_the_freshest_wins():
    roster = Roster(3, leader=0, horizon_steps=10)
    at = np.array([[100.0, 0.0, 0.0], [0.0, 0.0, 0.0], [-200.0, 0.0, 0.0]])
    roster.update(_rows([], [], [], []), now_s=1.0, step=1, believed=at)
    # Robot 1 hears the leader's HELLO (its position as sent) at 1.3 s.
    roster.update(_rows([1], [0], [1.3], [1], [[110.0, 0.0, 0.0]]), now_s=2.0, step=2, believed=at)
    assert roster.leader_heard_s[1] == 1.3
    np.testing.assert_allclose(roster.leader_position[1], [110.0, 0.0, 0.0])
    # Robot 2 hears 1's HELLO of step 2: it carries 1's fix of the leader.
    roster.update(_rows([2], [1], [2.4], [2]), now_s=3.0, step=3, believed=at)
    assert roster.leader_heard_s[2] == 1.3
    np.testing.assert_allclose(roster.leader_position[2], [110.0, 0.0, 0.0])
    # An older fix offered later never replaces a fresher one.
    roster.update(_rows([2], [1], [0.2], [1]), now_s=4.0, step=4, believed=at)
    assert roster.leader_heard_s[2] == 1.3


def test_the_leader_waits_only_for_members_silent_longer_than_the_timeout_and_gives_up_after_the_wait():
    roster = Roster(4, leader=0, horizon_steps=10)
    roster.update(_rows([0, 0, 0], [1, 2, 3], [99.0, 85.0, 50.0], [-1, -1, -1]), now_s=100.0, step=1,
                  believed=_positions(4))
    # Silent 1 s, 15 s and 50 s: with a 10 s timeout and 30 s of waiting, only robot 2 is waited for.
    assert roster.missing(0, 100.0, timeout_s=10.0, wait_s=30.0).tolist() == [2]
    # Never heard of: not a member the leader waits for.
    fresh = Roster(4, leader=0, horizon_steps=10)
    assert fresh.missing(0, 100.0, timeout_s=10.0, wait_s=30.0).shape[0] == 0


def test_rounds_older_than_the_horizon_are_forgotten():
    roster = Roster(2, leader=0, horizon_steps=3)
    for k in range(1, 10):
        roster.update(_rows([0], [1], [k - 0.5], [k - 1]), now_s=float(k), step=k, believed=_positions(2))
    assert len(roster._sent) <= 4


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 6), st.integers(0, 2**32 - 1))
def test_heard_times_never_fall_and_never_run_ahead_of_the_clock(n: int, seed: int):
    rng = np.random.default_rng(seed)
    roster = Roster(n, leader=0, horizon_steps=4)
    before = roster.heard_s.copy()
    for k in range(1, 12):
        now = float(k)
        m = int(rng.integers(0, n * n))
        owner, nbr = rng.integers(0, n, m), rng.integers(0, n, m)
        keep = owner != nbr
        sent = now - rng.uniform(0.0, 3.0, m)
        steps = np.maximum(k - 1 - rng.integers(0, 3, m), -1)
        roster.update(_rows(owner[keep], nbr[keep], sent[keep], steps[keep]), now_s=now, step=k,
                      believed=_positions(n))
        assert (roster.heard_s >= before).all()
        assert (roster.heard_s <= now).all()
        assert (np.diag(roster.heard_s) == now).all()
        before = roster.heard_s.copy()
