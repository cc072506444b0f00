"""Tests for netswarm.metrics.hierarchy: believed hop indices against the true Rc-graph."""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from netswarm.config import PathConfig
from netswarm.geometry.paths import build_path
from netswarm.metrics.hierarchy import HopMetricsAccumulator, true_hop_distances
from netswarm.radio.packets import NO_HOP


def _both_ways(edges: list[tuple[int, int]]) -> tuple[np.ndarray, np.ndarray]:
    pairs = sorted(set(edges) | {(b, a) for a, b in edges})
    arr = np.array(pairs, dtype=np.int64).reshape(-1, 2)
    return arr[:, 0], arr[:, 1]


@settings(max_examples=40, deadline=None)
@given(n=st.integers(1, 15), p=st.floats(0.0, 0.5), seed=st.integers(0, 10_000))
def test_true_hop_distances_match_networkx_bfs(n, p, seed):
    graph = nx.gnp_random_graph(n, p, seed=seed)
    src, dst = _both_ways(list(graph.edges))
    got = true_hop_distances(n, src, dst, np.ones(n, dtype=bool), 0)
    want = nx.single_source_shortest_path_length(graph, 0)
    np.testing.assert_array_equal(got, [want.get(i, NO_HOP) for i in range(n)])


@settings(max_examples=30, deadline=None)
@given(n=st.integers(1, 40), p=st.floats(0.0, 0.3), seed=st.integers(0, 10_000),
       dead=st.sets(st.integers(0, 39)), leader=st.integers(0, 39))
def test_dense_and_sparse_searches_give_the_same_hops(n, p, seed, dead, leader):
    import netswarm.metrics.hierarchy as hm
    graph = nx.gnp_random_graph(n, p, seed=seed)
    src, dst = _both_ways(list(graph.edges))
    alive = np.ones(n, dtype=bool)
    alive[[d for d in dead if d < n]] = False
    leader %= n
    dense = true_hop_distances(n, src, dst, alive, leader)
    saved = hm._DENSE_MAX
    hm._DENSE_MAX = 0  # force the sparse search
    try:
        sparse = true_hop_distances(n, src, dst, alive, leader)
    finally:
        hm._DENSE_MAX = saved
    np.testing.assert_array_equal(dense, sparse)


def test_dead_robots_carry_no_route():
    src, dst = _both_ways([(0, 1), (1, 2)])
    alive = np.array([True, False, True])
    np.testing.assert_array_equal(true_hop_distances(3, src, dst, alive, 0), [0, NO_HOP, NO_HOP])


LINE = build_path(PathConfig(kind="line", length_m=1000.0))
ORIGIN = np.zeros((4, 3))


def test_accumulator_scores_correctness_settling_loss_and_phantoms():
    src, dst = _both_ways([(0, 1), (1, 2)])
    alive = np.ones(4, dtype=bool)  # robot 3 is cut off from the leader
    acc = HopMetricsAccumulator(4, leader=0, path=LINE)
    acc.observe(0.0, np.array([0, NO_HOP, NO_HOP, NO_HOP]), alive, src, dst, ORIGIN, travelling=False)
    acc.observe(0.5, np.array([0, 1, 2, NO_HOP]), alive, src, dst, ORIGIN, travelling=True)
    acc.observe(1.0, np.array([0, 1, 2, 3]), alive, src, dst, ORIGIN, travelling=True)  # 3 claims a route
    out = acc.finish()
    assert out["hop_settle_s"] == 0.5
    assert out["hop_correct_fraction"] == 5 / 6
    assert out["lost_leader_max"] == 1 and out["lost_leader_final"] == 0
    assert out["hop_phantom_steps"] == 1
    assert out["hop_index_max"] == 3


def test_leader_front_time_is_when_the_leader_first_leads_along_the_path():
    src, dst = _both_ways([(0, 1), (1, 2), (2, 3)])
    alive = np.ones(4, dtype=bool)
    hop = np.array([0, 1, 2, 3])
    acc = HopMetricsAccumulator(4, leader=0, path=LINE)
    behind = np.array([[100.0, 0, 0], [200.0, 0, 0], [50.0, 0, 0], [0.0, 0, 0]])
    level = np.array([[300.0, 0, 0], [300.0, 0, 0], [150.0, 0, 0], [50.0, 0, 0]])
    acc.observe(10.0, hop, alive, src, dst, behind, travelling=True)   # travel clock starts: 0 s
    acc.observe(10.5, hop, alive, src, dst, behind, travelling=True)
    acc.observe(11.0, hop, alive, src, dst, level, travelling=True)    # abreast of the front: counts
    acc.observe(11.5, hop, alive, src, dst, behind, travelling=True)   # first time only
    assert acc.finish()["leader_front_s"] == 1.0


def test_accumulator_without_travel_has_no_correctness_fraction():
    acc = HopMetricsAccumulator(2, leader=0, path=LINE)
    assert math.isnan(acc.finish()["hop_correct_fraction"])
    assert math.isnan(acc.finish()["hop_settle_s"])


def test_accumulator_follows_a_graph_that_changes_after_rounds_without_change():
    # Rounds with the same true graph reuse the last search; a link lost, or a robot dying, must not.
    alive = np.ones(4, dtype=bool)
    hop = np.array([0, 1, 2, 3])
    acc = HopMetricsAccumulator(4, leader=0, path=LINE)
    chain = _both_ways([(0, 1), (1, 2), (2, 3)])
    for t in (0.0, 0.5):
        acc.observe(t, hop, alive, *chain, ORIGIN, travelling=True)
    dead = alive.copy()
    dead[2] = False
    acc.observe(1.0, hop, dead, *chain, ORIGIN, travelling=True)  # 2 dies: 3 has no route
    acc.observe(1.5, hop, alive, *_both_ways([(0, 1), (1, 2)]), ORIGIN, travelling=True)  # 3 cut off
    out = acc.finish()
    assert out["hop_correct_fraction"] == 9 / 11  # 3 + 3 right, then 1 of 2, then 2 of 3 followers
    assert out["hop_phantom_steps"] == 2
