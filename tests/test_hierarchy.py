"""Tests for netswarm.protocol.hierarchy: hop-index propagation by the paper's rule and the robust rule."""

from __future__ import annotations

from collections.abc import Callable

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from netswarm.config import HopRule
from netswarm.protocol.hierarchy import (
    HopIndexProtocol,
    RobustHopState,
    choose_leader,
    paper_hop_indices,
    robust_hop_indices,
)
from netswarm.protocol.neighbours import NeighbourTables, TableView
from netswarm.radio.packets import NO_HOP, Hello, Role

PERIOD_S = 1.0
CONTROL_S = 0.5
TIMEOUT_S = 3.5

LinkLost = Callable[[float, int, int], bool]


def _never(t_s: float, sender: int, receiver: int) -> bool:
    return False


def _true_hops(graph: nx.Graph, leader: int) -> np.ndarray:
    dist = nx.single_source_shortest_path_length(graph, leader)
    return np.array([dist.get(i, NO_HOP) for i in range(graph.number_of_nodes())], dtype=np.int64)


def _run_static(graph: nx.Graph, leader: int, rule: HopRule, *, t_end_s: float,
                lost: LinkLost = _never) -> list[tuple[float, np.ndarray]]:
    """Drive real neighbour tables and the protocol over a fixed topology: HELLOs once a second at
    staggered phases, delivered instantly to graph neighbours unless ``lost``; a control round every
    0.5 s flushes, expires and updates the indices. Returns (time, indices) after every round."""
    n = graph.number_of_nodes()
    tables = NeighbourTables(n, TIMEOUT_S)
    proto = HopIndexProtocol(n, leader, rule, control_period_s=CONTROL_S, timeout_s=6.0, window_s=8.0,
                             max_index=n - 1)
    phase = [(0.37 * i) % PERIOD_S for i in range(n)]
    seq = [0] * n
    history = []
    t = 0.0
    while t <= t_end_s:
        for i in range(n):
            # HELLOs sent in (t - CONTROL_S, t] land before this round.
            k = np.floor((t - phase[i]) / PERIOD_S)
            sent = phase[i] + k * PERIOD_S
            if k < 0 or sent <= t - CONTROL_S:
                continue
            role = Role.LEADER if i == leader else Role.FOLLOWER
            hello = Hello(i, seq[i], sent, 0.0, 0.0, 0.0, int(role), int(proto.hop[i]), False,
                          int(proto.epoch[i]))
            seq[i] += 1
            rx = np.array([j for j in graph.neighbors(i) if not lost(sent, i, j)], dtype=np.int64)
            tables.receive(sent, hello, rx)
        tables.flush()
        tables.expire(t)
        proto.update(tables.view(), t)
        history.append((t, proto.hop.copy()))
        t += CONTROL_S
    return history


def _grid(rows: int, cols: int) -> nx.Graph:
    return nx.convert_node_labels_to_integers(nx.grid_2d_graph(rows, cols), ordering="sorted")


# --------------------------------------------------------------------------------------- pure rules
def test_paper_rule_is_one_more_than_the_lowest_index_in_the_table():
    owner = np.array([1, 1, 2, 3, 3])
    hop = np.array([0, 2, 1, NO_HOP, 5])
    np.testing.assert_array_equal(paper_hop_indices(owner, hop, 5, leader=0), [0, 1, 2, 6, NO_HOP])


def test_leader_index_is_zero_whatever_its_table_says():
    np.testing.assert_array_equal(paper_hop_indices(np.array([0]), np.array([3]), 2, leader=0), [0, NO_HOP])


def test_robust_rule_ignores_entries_whose_epoch_lags_beyond_the_window():
    state = RobustHopState.empty(3)
    # Robot 2 holds robot 1 at index 1 with a fresh epoch, and the leader at index 0 with an epoch 20
    # rounds old (a HELLO that was delayed, or a link that has since broken).
    owner = np.array([2, 2])
    hop = np.array([1, 0])
    epoch = np.array([100, 80])
    out, adv = robust_hop_indices(owner, hop, epoch, 3, 0, state, now_s=0.0, timeout_s=6.0, window=16,
                                  max_index=2)
    assert out[2] == 2  # the stale index-0 entry does not count
    assert adv[2] == 100


def test_robust_rule_drops_indices_above_the_bound():
    state = RobustHopState.empty(3)
    out, _ = robust_hop_indices(np.array([2]), np.array([5]), np.array([1]), 3, 0, state, now_s=0.0,
                                timeout_s=6.0, window=16, max_index=2)
    assert out[2] == NO_HOP


def test_robust_rule_forgets_the_leader_once_its_epoch_stops_advancing():
    state = RobustHopState.empty(2)
    args = (np.array([1]), np.array([0]), np.array([7]), 2, 0, state)
    first, _ = robust_hop_indices(*args, now_s=0.0, timeout_s=6.0, window=16, max_index=1)
    later, _ = robust_hop_indices(*args, now_s=7.0, timeout_s=6.0, window=16, max_index=1)
    assert first[1] == 1
    assert later[1] == NO_HOP


def test_tables_store_the_leader_epoch_carried_in_the_hello():
    tables = NeighbourTables(2, TIMEOUT_S)
    tables.receive(0.0, Hello(0, 0, 0.0, 0.0, 0.0, 0.0, int(Role.LEADER), 0, False, 42),
                   np.array([1]))
    tables.flush()
    view = tables.view()
    np.testing.assert_array_equal(view.leader_seq, [42])
    np.testing.assert_array_equal(view.hop_index, [0])


@settings(max_examples=40, deadline=None)
@given(n=st.integers(2, 12), p=st.floats(0.15, 0.6), seed=st.integers(0, 10_000),
       rule=st.sampled_from(list(HopRule)))
def test_synchronous_rounds_converge_to_true_hop_distances(n, p, seed, rule):
    # Every robot hears every neighbour's last index each round: after (diameter + 1) rounds the indices
    # are exactly the BFS distances, unreachable robots included, under either rule.
    graph = nx.gnp_random_graph(n, p, seed=seed)
    edges = np.array([(a, b) for a, b in graph.edges] + [(b, a) for a, b in graph.edges],
                     dtype=np.int64).reshape(-1, 2)
    order = np.lexsort((edges[:, 1], edges[:, 0]))
    owner, nbr = edges[order, 0], edges[order, 1]
    proto = HopIndexProtocol(n, 0, rule, control_period_s=1.0, timeout_s=6.0, window_s=8.0,
                             max_index=n - 1)
    for r in range(n + 1):
        k = owner.shape[0]
        view = TableView(owner=owner, neighbour=nbr, position=np.zeros((k, 3)), heard_at_s=np.zeros(k),
                         sent_at_s=np.zeros(k), seq=np.zeros(k, dtype=np.int64),
                         role=np.zeros(k, dtype=np.int64), hop_index=proto.hop[nbr].copy(),
                         arrived=np.zeros(k, dtype=bool), leader_seq=proto.epoch[nbr].copy())
        proto.update(view, float(r))
    np.testing.assert_array_equal(proto.hop, _true_hops(graph, 0))


# --------------------------------------------------------------------------------------- static network
@pytest.mark.parametrize("rule", list(HopRule))
def test_indices_equal_true_hop_distances_on_a_static_topology_with_a_perfect_network(rule):
    graph = _grid(3, 5)
    history = _run_static(graph, leader=7, rule=rule, t_end_s=15.0)
    truth = _true_hops(graph, 7)
    settled = [t for t, hop in history if np.array_equal(hop, truth)]
    assert settled, "indices never matched the true hop distances"
    # Once right they stay right: nothing changes on a static, lossless network.
    assert all(np.array_equal(hop, truth) for t, hop in history if t >= settled[0])
    assert settled[0] <= 8.0  # at most ~1.5 s a hop over a diameter of 4 hops


@pytest.mark.parametrize("rule", list(HopRule))
def test_indices_recover_after_a_burst_of_loss(rule):
    graph = _grid(3, 4)
    truth = _true_hops(graph, 0)

    def burst(t_s: float, sender: int, receiver: int) -> bool:
        return 20.0 <= t_s < 30.0  # ten silent seconds: every entry expires

    history = _run_static(graph, leader=0, rule=rule, t_end_s=50.0, lost=burst)
    during = [hop for t, hop in history if 25.0 <= t < 30.0]
    assert all((hop[1:] == NO_HOP).all() for hop in during)  # the burst wiped every table
    after = [t for t, hop in history if t >= 30.0 and np.array_equal(hop, truth)]
    assert after and after[0] <= 38.0
    assert all(np.array_equal(hop, truth) for t, hop in history if t >= after[0])


def _cut_leader_at(t_cut_s: float, leader: int) -> LinkLost:
    def lost(t_s: float, sender: int, receiver: int) -> bool:
        return t_s >= t_cut_s and leader in (sender, receiver)
    return lost


def test_paper_rule_counts_to_infinity_when_the_leader_is_cut_off():
    # The failure the robust rule guards against: cut off, the followers derive indices from each
    # other's stale ones and count up without bound, never admitting they have lost the leader.
    graph = _grid(2, 4)
    history = _run_static(graph, leader=0, rule=HopRule.PAPER, t_end_s=80.0,
                          lost=_cut_leader_at(10.0, 0))
    final = history[-1][1]
    assert (final[1:] != NO_HOP).all()
    assert final[1:].min() > graph.number_of_nodes()  # no shortest path is that long
    maxima = [int(hop[1:].max()) for t, hop in history if t >= 20.0]
    assert maxima[-1] > maxima[0]  # still climbing


def test_robust_rule_never_counts_to_infinity_when_the_leader_is_cut_off():
    graph = _grid(2, 4)
    n = graph.number_of_nodes()
    history = _run_static(graph, leader=0, rule=HopRule.ROBUST, t_end_s=80.0,
                          lost=_cut_leader_at(10.0, 0))
    assert max(int(hop.max()) for _, hop in history) <= n - 1
    # Within the freshness timeout (6 s) plus a HELLO or two, every follower admits it is lost.
    assert all((hop[1:] == NO_HOP).all() for t, hop in history if t >= 20.0)


def test_robust_rule_recovers_when_the_leader_comes_back():
    graph = _grid(2, 4)

    def outage(t_s: float, sender: int, receiver: int) -> bool:
        return 10.0 <= t_s < 40.0 and 0 in (sender, receiver)

    history = _run_static(graph, leader=0, rule=HopRule.ROBUST, t_end_s=60.0, lost=outage)
    np.testing.assert_array_equal(history[-1][1], _true_hops(graph, 0))


# --------------------------------------------------------------------------------------- leader choice
def test_leader_defaults_to_the_robot_nearest_the_centroid():
    pos = np.array([[0.0, 0.0, 0.0], [100.0, 0.0, 0.0], [200.0, 0.0, 0.0], [310.0, 0.0, 0.0]])
    wps = np.array([[0.0, 0.0, 0.0], [1000.0, 0.0, 0.0]])
    assert choose_leader(pos, wps, leader_id=None, choice="centre") == 2  # centroid at x = 152.5


def test_front_choice_picks_the_robot_furthest_along_the_first_leg():
    pos = np.array([[0.0, 0.0, 0.0], [100.0, 50.0, 0.0], [-200.0, 0.0, 0.0]])
    wps = np.array([[0.0, 0.0, 0.0], [0.0, 1000.0, 0.0]])
    assert choose_leader(pos, wps, leader_id=None, choice="front") == 1


def test_explicit_leader_id_wins():
    pos = np.zeros((3, 3))
    assert choose_leader(pos, np.zeros((2, 3)), leader_id=2, choice="centre") == 2


def test_a_robots_tail_is_the_largest_index_heard_of_behind_it():
    from netswarm.protocol.hierarchy import tail_hops

    # Chain 0 - 1 - 2 - 3 (indices 0..3); robot 1 also hears robot 4, a stray with no index.
    owner = np.array([0, 1, 1, 1, 2, 2, 3])
    nbr = np.array([1, 0, 2, 4, 1, 3, 2])
    hop = np.array([0, 1, 2, 3, NO_HOP])
    tails_heard = np.array([3, 3, 3, 9, 3, 3, 3])  # what each row's HELLO advertised
    tail = tail_hops(owner, hop[nbr], tails_heard, hop)
    # Robot 0 takes robot 1's tail (index 1 > 0); robot 1 takes robot 2's but not the stray's (no index)
    # nor robot 0's (index 0 is not behind it); robot 3 has nobody behind it.
    np.testing.assert_array_equal(tail, [3, 3, 3, 3, NO_HOP])


def test_a_robots_link_is_its_distance_to_its_nearest_row_with_a_lower_index():
    from netswarm.protocol.hierarchy import link_lengths

    # Robot 1 (index 1) hears the leader at 250 m and robot 2 (index 2, behind) at 100 m; robot 2 hears
    # robot 1 at 100 m and robot 3 (same index) at 10 m; robot 3 keeps index 2 but its rows are gone.
    owner = np.array([0, 1, 1, 2, 2])
    nbr = np.array([1, 0, 2, 1, 3])
    dist = np.array([250.0, 250.0, 100.0, 100.0, 10.0])
    hop = np.array([0, 1, 2, 2, NO_HOP])
    link = link_lengths(owner, hop[nbr], dist, hop, 5, broken_m=300.0)
    # The leader's link is its nearest row; robot 2 ignores its peer; robot 3 holds an index with no
    # row to hold it by: broken; robot 4 has no index, so no link.
    np.testing.assert_array_equal(link, [250.0, 250.0, 100.0, 300.0, 0.0])


def test_a_robots_stretch_is_the_longest_link_heard_of_behind_it():
    from netswarm.protocol.hierarchy import tail_stretch

    # Chain 0 - 1 - 2 - 3; robot 1 also hears robot 4, a stray without an index advertising 999 m.
    owner = np.array([0, 1, 1, 1, 2, 2, 3])
    nbr = np.array([1, 0, 2, 4, 1, 3, 2])
    hop = np.array([0, 1, 2, 3, NO_HOP])
    link = np.array([200.0, 200.0, 290.0, 150.0, 0.0])
    heard = np.array([290.0, 0.0, 290.0, 999.0, 200.0, 150.0, 290.0])  # each row's advertised stretch
    stretch = tail_stretch(owner, hop[nbr], heard, hop, link)
    # Robot 0 and 1 take robot 2's 290 m from behind; robot 2 its own link; nobody takes the stray's,
    # nor a stretch from ahead (robot 3 hears robot 2's 290 m but robot 2 is not behind it).
    np.testing.assert_array_equal(stretch, [290.0, 290.0, 290.0, 150.0, 0.0])


@given(st.integers(2, 12), st.integers(0, 2**31 - 1))
@settings(max_examples=60, deadline=None)
def test_a_stretch_is_never_shorter_than_the_robots_own_link(n: int, seed: int):
    from netswarm.protocol.hierarchy import link_lengths, tail_stretch

    rng = np.random.default_rng(seed)
    owner, nbr = np.nonzero(rng.random((n, n)) < 0.5)
    keep = owner != nbr
    owner, nbr = owner[keep], nbr[keep]
    hop = rng.integers(-1, 4, n)
    dist = rng.uniform(0.0, 300.0, owner.shape[0])
    link = link_lengths(owner, hop[nbr], dist, hop, n, broken_m=300.0)
    stretch = tail_stretch(owner, hop[nbr], rng.uniform(0.0, 300.0, owner.shape[0]), hop, link)
    assert np.all(stretch >= link)
    assert np.all(stretch[hop == NO_HOP] == 0.0)
