"""Tests for netswarm.metrics: Jain's index, connected components and the running accumulator."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from netswarm.metrics import MetricsAccumulator, components, jain_index

N = 4
RC = 300.0
RD = 260.0
PERIOD = 0.5
_E_I = np.zeros(0, dtype=np.int64)
_E_F = np.zeros(0, dtype=np.float64)

# Filler for the RunMetrics fields the accumulator does not compute itself.
_FINISH_FIELDS = dict(
    n_robots=N, path_length_m=1.0, init_time_s=0.0, init_biconnected=True, arrived_fraction=1.0,
    travel_time_s=1.0, completion_time_s=1.0, travel_distance_m=1.0, travel_efficiency=1.0,
    travel_variance_index=1.0, member_loss=0, false_arrivals=0, progress_mean_m=1.0,
    travel_efficiency_progress=1.0, travel_distance_to_t_m=1.0, packets_sent=0, packet_delivery_ratio=1.0,
    latency_mean_s=0.0, latency_max_s=0.0, sim_time_s=1.0, timed_out=False,
)


def _edges(pairs: list[tuple[int, int]]) -> tuple[np.ndarray, np.ndarray]:
    """Symmetric edge list sorted by src ascending (as the medium produces it)."""
    both = sorted({(a, b) for a, b in pairs} | {(b, a) for a, b in pairs})
    if not both:
        return _E_I, _E_I
    arr = np.array(both, dtype=np.int64)
    return arr[:, 0].copy(), arr[:, 1].copy()


# --------------------------------------------------------------------------------------- jain_index
def test_jain_index_is_one_for_equal_values():
    assert jain_index(np.full(7, 123.4)) == pytest.approx(1.0)


def test_jain_index_is_one_over_n_for_single_nonzero():
    assert jain_index(np.array([0.0, 0.0, 5.0, 0.0, 0.0])) == pytest.approx(1.0 / 5.0)


def test_jain_index_matches_eq8_by_hand():
    # (1 + 2 + 3)^2 / (3 * (1 + 4 + 9)) = 36 / 42
    assert jain_index(np.array([1.0, 2.0, 3.0])) == pytest.approx(36.0 / 42.0)


def test_jain_index_of_empty_is_nan():
    assert math.isnan(jain_index(np.zeros(0)))


@given(st.lists(st.floats(min_value=0.0, max_value=1e6), min_size=1, max_size=30))
def test_jain_index_lies_between_one_over_n_and_one(values):
    x = np.array(values)
    j = jain_index(x)
    assert 1.0 / x.shape[0] - 1e-12 <= j <= 1.0 + 1e-12


# --------------------------------------------------------------------------------------- components
def test_components_counts_two_groups():
    src, dst = _edges([(0, 1), (1, 2), (3, 4)])
    n_comp, labels = components(5, src, dst, np.ones(5, dtype=bool))
    assert n_comp == 2
    assert labels[0] == labels[1] == labels[2]
    assert labels[3] == labels[4]
    assert labels[0] != labels[3]


def test_components_without_edges_are_singletons():
    n_comp, labels = components(3, _E_I, _E_I, np.ones(3, dtype=bool))
    assert n_comp == 3
    assert len(set(labels.tolist())) == 3


def test_components_single_chain_is_connected():
    src, dst = _edges([(0, 1), (1, 2), (2, 3), (3, 4), (4, 5)])
    n_comp, _ = components(6, src, dst, np.ones(6, dtype=bool))
    assert n_comp == 1


def test_components_ignore_edges_through_excluded_nodes():
    src, dst = _edges([(0, 1), (1, 2), (3, 4)])
    nodes = np.array([True, False, True, True, True])
    _, labels = components(5, src, dst, nodes)
    assert labels[0] != labels[2]  # their only link ran through node 1
    assert labels[3] == labels[4]


def test_components_match_networkx_on_random_graphs():
    nx = pytest.importorskip("networkx")
    rng = np.random.default_rng(0)
    for _ in range(20):
        n = int(rng.integers(1, 15))
        pairs = [(int(a), int(b)) for a, b in rng.integers(0, n, size=(int(rng.integers(0, 2 * n)), 2))
                 if a != b]
        src, dst = _edges(pairs)
        n_comp, labels = components(n, src, dst, np.ones(n, dtype=bool))
        g = nx.Graph()
        g.add_nodes_from(range(n))
        g.add_edges_from(pairs)
        assert n_comp == nx.number_connected_components(g)
        for comp in nx.connected_components(g):
            assert len({int(labels[v]) for v in comp}) == 1


# ------------------------------------------------------------------------------ MetricsAccumulator
def _observe(acc: MetricsAccumulator, *, keys, pairs=((0, 1), (1, 2), (2, 3)), alive=None) -> bool:
    src, dst = _edges(list(pairs))
    return acc.observe(
        alive=np.ones(acc.n, dtype=bool) if alive is None else np.asarray(alive, dtype=bool),
        src=src, dst=dst, dist=np.full(src.shape[0], RD), near_dist=np.full(src.shape[0], RD),
        table_keys=np.array(sorted(keys), dtype=np.int64),
        table_age_s=np.zeros(len(keys)), table_true_dist=np.full(len(keys), RD),
    )


def _key(owner: int, neighbour: int) -> int:
    return owner * N + neighbour


BASE_KEYS = [_key(0, 1), _key(1, 0), _key(1, 2), _key(2, 1), _key(2, 3), _key(3, 2)]


def test_stability_is_one_when_table_keys_never_change():
    acc = MetricsAccumulator(N, RC, RD, PERIOD)
    for _ in range(6):
        _observe(acc, keys=BASE_KEYS)
    assert acc.stability() == 1.0


def test_stability_drops_by_one_over_nq_when_one_robot_changes_once():
    steps = 6
    q = steps - 1  # transitions between consecutive observations
    acc = MetricsAccumulator(N, RC, RD, PERIOD)
    for t in range(steps):
        keys = [*BASE_KEYS, _key(0, 3)] if t >= 3 else BASE_KEYS  # robot 0 gains a neighbour once
        _observe(acc, keys=keys)
    assert acc.stability() == pytest.approx(1.0 - (1.0 / q) / N)


def test_stability_counts_each_changed_step_per_robot():
    steps = 5
    q = steps - 1
    acc = MetricsAccumulator(N, RC, RD, PERIOD)
    for t in range(steps):
        # robot 2 loses neighbour 3 at t=2 and gets it back at t=3: two changed transitions
        keys = [k for k in BASE_KEYS if k != _key(2, 3)] if t == 2 else BASE_KEYS
        _observe(acc, keys=keys)
    np.testing.assert_array_equal(acc.changes, [0, 0, 2, 0])
    assert acc.stability() == pytest.approx(1.0 - (2.0 / q) / N)


def _observe_velocity(acc: MetricsAccumulator, velocity, moving) -> None:
    src, dst = _edges([(0, 1), (1, 2), (2, 3)])
    acc.observe(alive=np.ones(acc.n, dtype=bool), src=src, dst=dst, dist=np.full(3, RD),
                near_dist=np.full(3, RD), table_keys=np.array(sorted(BASE_KEYS), dtype=np.int64),
                table_age_s=np.zeros(6), table_true_dist=np.full(6, RD),
                velocity=np.asarray(velocity, dtype=float), moving=np.asarray(moving, dtype=bool))


def test_chatter_is_the_mean_change_of_velocity_between_rounds_of_moving_robots():
    acc = MetricsAccumulator(N, RC, RD, PERIOD)
    _observe_velocity(acc, [[10.0, 0.0, 0.0], [0.0, 0.0, 0.0], [5.0, 0.0, 0.0], [1.0, 0.0, 0.0]], [True] * N)
    # Robot 0's command swings by 6 m/s, robot 1's by 5 (3-4-5), robot 2 holds; robot 3 arrived (stopped):
    # its drop to zero is not chatter.
    _observe_velocity(acc, [[4.0, 0.0, 0.0], [3.0, 4.0, 0.0], [5.0, 0.0, 0.0], [0.0, 0.0, 0.0]],
                      [True, True, True, False])
    assert acc.finish(**_FINISH_FIELDS).velocity_change_mean_mps == pytest.approx((6.0 + 5.0 + 0.0) / 3)


def test_chatter_is_undefined_before_two_rounds_with_velocities():
    acc = MetricsAccumulator(N, RC, RD, PERIOD)
    _observe_velocity(acc, [[1.0, 0.0, 0.0]] * N, [True] * N)
    assert math.isnan(acc.finish(**_FINISH_FIELDS).velocity_change_mean_mps)


def test_stability_with_single_observation_is_one():
    acc = MetricsAccumulator(N, RC, RD, PERIOD)
    _observe(acc, keys=BASE_KEYS)
    assert acc.stability() == 1.0


def test_observe_reports_connectivity_of_true_graph():
    acc = MetricsAccumulator(N, RC, RD, PERIOD)
    assert _observe(acc, keys=BASE_KEYS) is True
    assert _observe(acc, keys=BASE_KEYS, pairs=((0, 1), (2, 3))) is False


def test_dead_isolated_robot_does_not_break_connectivity():
    acc = MetricsAccumulator(N, RC, RD, PERIOD)
    assert _observe(acc, keys=BASE_KEYS, pairs=((0, 1), (1, 2)), alive=[True, True, True, False]) is True


def test_connected_fraction_counts_connected_steps():
    acc = MetricsAccumulator(N, RC, RD, PERIOD)
    pattern = [True, True, False, True, False]
    for ok in pattern:
        _observe(acc, keys=BASE_KEYS, pairs=((0, 1), (1, 2), (2, 3)) if ok else ((0, 1), (2, 3)))
    assert acc.steps == 5
    assert acc.connected_steps == 3
    result = acc.finish(**_FINISH_FIELDS)
    assert result.connected_fraction == pytest.approx(3.0 / 5.0)
    assert result.control_steps == 5
    assert result.topology_stability == 1.0


def test_finish_reports_neighbour_deviation_and_table_errors():
    acc = MetricsAccumulator(N, RC, RD, PERIOD)
    src, dst = _edges([(0, 1)])
    acc.observe(alive=np.ones(N, dtype=bool), src=src, dst=dst,
                dist=np.array([250.0, 280.0]), near_dist=np.array([250.0, 280.0]),
                table_keys=np.array([_key(0, 1), _key(2, 3)], dtype=np.int64),
                table_age_s=np.array([1.0, 3.0]), table_true_dist=np.array([250.0, 400.0]))
    r = acc.finish(**_FINISH_FIELDS)
    assert r.neighbour_deviation_mean_m == pytest.approx(15.0)
    assert r.neighbour_deviation_max_m == pytest.approx(20.0)
    assert r.closest_approach_m == pytest.approx(250.0)
    assert r.table_age_mean_s == pytest.approx(2.0)
    assert r.table_missing_fraction == pytest.approx(0.5)  # key 1*4+0 is missing from the tables
    assert r.table_out_of_range_fraction == pytest.approx(0.5)


def test_stability_mark_difference_gives_the_counts_between_two_marks():
    acc = MetricsAccumulator(N, RC, RD, PERIOD)
    _observe(acc, keys=BASE_KEYS)
    _observe(acc, keys=[*BASE_KEYS, _key(0, 3)])  # robot 0 changes
    start = acc.stability_mark()
    _observe(acc, keys=[*BASE_KEYS, _key(0, 3), _key(3, 0)])  # robot 3 changes
    _observe(acc, keys=[*BASE_KEYS, _key(0, 3), _key(3, 0)])
    end = acc.stability_mark()
    np.testing.assert_array_equal(end[0] - start[0], [0, 0, 0, 1])
    assert end[1] - start[1] == 2


def test_ever_split_and_longest_split_s_from_the_longest_run_of_disconnected_steps():
    acc = MetricsAccumulator(N, RC, RD, PERIOD)
    split = ((0, 1), (2, 3))
    for ok in [True, False, True, False, False, False, True, False, False]:
        _observe(acc, keys=BASE_KEYS, pairs=((0, 1), (1, 2), (2, 3)) if ok else split)
    r = acc.finish(**_FINISH_FIELDS)
    assert r.ever_split is True
    assert r.longest_split_s == pytest.approx(3 * PERIOD)


def test_a_swarm_never_split_reports_no_split():
    acc = MetricsAccumulator(N, RC, RD, PERIOD)
    for _ in range(4):
        _observe(acc, keys=BASE_KEYS)
    r = acc.finish(**_FINISH_FIELDS)
    assert r.ever_split is False
    assert r.longest_split_s == 0.0


def _fold(start_x: list[float], end_x: list[float], odometer: list[float], arrival: list[float]):
    from netswarm.config import PathConfig
    from netswarm.geometry.paths import build_path
    from netswarm.metrics import fold_run
    from netswarm.radio.counters import ChannelCounters

    n = len(start_x)
    pos = lambda xs: np.array([[x, 0.0, 0.0] for x in xs])  # noqa: E731
    src, dst = _edges([(i, i + 1) for i in range(n - 1)])
    return fold_run(MetricsAccumulator(n, RC, RD, 0.5), n_robots=n,
                    path=build_path(PathConfig(kind="line", length_m=1000.0)), range_m=RC,
                    init_time_s=0.0, init_biconnected=True, alive=np.ones(n, dtype=bool), src=src, dst=dst,
                    true_pos=pos(end_x), start_pos=pos(start_x), odometer_m=np.array(odometer),
                    arrival_s=np.array(arrival), counters=ChannelCounters(), sim_time_s=100.0,
                    timed_out=False)


def test_progress_is_counted_from_each_robots_own_start():
    # Robot 0 starts 100 m ahead of S and goes straight to T: it made 900 m of progress over 900 m.
    m = _fold([100.0, 0.0], [1000.0, 800.0], [900.0, 800.0], [50.0, 60.0])
    assert m.progress_mean_m == pytest.approx(850.0)
    assert m.travel_efficiency_progress == pytest.approx(1.0)
    # Distance travelled plus distance still to go: robot 1 stands 200 m short of T.
    assert m.travel_distance_to_t_m == pytest.approx((900.0 + 1000.0) / 2)


def test_a_robot_that_stopped_far_from_the_arrived_group_is_a_false_arrival():
    # Robot 1 believes it arrived but truly stands 500 m behind robot 0 (beyond Rc): not arrived, so the
    # paper's motion metrics are undefined and T averages the true arrival only.
    m = _fold([0.0, 0.0], [1000.0, 500.0], [1000.0, 500.0], [50.0, 40.0])
    assert m.false_arrivals == 1 and m.arrived_fraction == 0.5
    assert m.travel_time_s == 50.0
    assert math.isnan(m.travel_efficiency) and math.isnan(m.completion_time_s)
