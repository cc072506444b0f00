"""Tests for netswarm.protocol.start: the distributed travel start (readiness counts, flooded order)."""

from __future__ import annotations

import numpy as np
import pytest

from netswarm.config import parse_scenario
from netswarm.protocol.neighbours import TableView
from netswarm.protocol.start import StartProtocol, readiness_counts
from netswarm.sim import run


def _view(owner, neighbour, ready_hops, start_at_s=None) -> TableView:
    k = len(owner)
    return TableView(
        owner=np.asarray(owner, dtype=np.int64), neighbour=np.asarray(neighbour, dtype=np.int64),
        position=np.zeros((k, 3)), heard_at_s=np.zeros(k), sent_at_s=np.zeros(k),
        seq=np.zeros(k, dtype=np.int64), role=np.zeros(k, dtype=np.int64),
        hop_index=np.full(k, -1, dtype=np.int64), arrived=np.zeros(k, dtype=bool),
        ready_hops=np.asarray(ready_hops, dtype=np.int64),
        start_at_s=np.full(k, np.inf) if start_at_s is None else np.asarray(start_at_s, dtype=float))


def _ring(n: int) -> tuple[list[int], list[int]]:
    """Every robot hears its two ring neighbours: the smallest biconnected swarm."""
    owner, nbr = [], []
    for i in range(n):
        owner += [i, i]
        nbr += sorted([(i - 1) % n, (i + 1) % n])
    return owner, nbr


def _protocol(n: int, **kw) -> StartProtocol:
    args = {"settle_speed_mps": 2.0, "min_s": 3.0, "deadline_s": 120.0, "delay_s": 5.0, "hops": n - 1}
    return StartProtocol(n, **{**args, **kw})


def test_a_ready_robots_count_is_one_more_than_its_least_ready_neighbour():
    counts = readiness_counts(np.array([0, 0, 1, 1]), np.array([3, 1, 4, 4]),
                              np.array([True, True]), cap=9)
    np.testing.assert_array_equal(counts, [2, 5])


def test_an_unready_robot_counts_zero_and_counts_stop_at_the_cap():
    counts = readiness_counts(np.array([0, 0, 1, 1]), np.array([8, 8, 8, 8]),
                              np.array([False, True]), cap=9)
    np.testing.assert_array_equal(counts, [0, 9])


def _drive(proto: StartProtocol, n: int, rounds: int, *, speed=None, t0: float = 10.0,
           period_s: float = 1.0) -> list[tuple[float, np.ndarray]]:
    """Run rounds over a ring where each robot hears what its neighbours advertised the round before."""
    owner, nbr = _ring(n)
    speed = np.zeros(n) if speed is None else speed
    alive = np.ones(n, dtype=bool)
    out = []
    for k in range(rounds):
        now = t0 + k * period_s
        heard = _view(owner, nbr, proto.ready_hops[nbr], proto.start_at_s[nbr])
        res = proto.update(heard, speed, alive, now)
        out.append((now, res.started))
    return out


def test_a_settled_ring_orders_a_start_and_every_robot_starts_at_the_ordered_time():
    n = 8
    proto = _protocol(n)
    rounds = _drive(proto, n, 30)
    assert proto.started.all()
    starts = {float(t) for t in proto.started_at_s}
    assert len(starts) == 1, "the flooded start time reaches every robot before it falls due"
    first_order = min(t for t, _ in rounds if np.isfinite(proto.start_at_s).any())
    assert starts.pop() >= first_order + 5.0 - 1.0  # about start_delay_s after the first order


def test_a_robot_that_is_still_moving_holds_the_start_back_until_it_settles():
    n = 8
    proto = _protocol(n)
    speed = np.zeros(n)
    speed[3] = 10.0  # above the settle speed
    _drive(proto, n, 40, speed=speed)
    assert not proto.started.any()
    assert proto.ready_hops.max() < n - 1


def test_a_robot_with_a_single_neighbour_is_never_ready():
    proto = _protocol(2, hops=1)
    view = _view([0, 1], [1, 0], [1, 1])
    for k in range(20):
        proto.update(view, np.zeros(2), np.ones(2, dtype=bool), 10.0 + k)
    assert not proto.started.any()
    np.testing.assert_array_equal(proto.ready_hops, [0, 0])


def test_every_robot_starts_at_the_deadline_whatever_it_has_heard():
    proto = _protocol(2, hops=1, deadline_s=50.0)
    view = _view([0, 1], [1, 0], [0, 0])
    proto.update(view, np.zeros(2), np.ones(2, dtype=bool), 49.5)
    assert not proto.started.any()
    res = proto.update(view, np.zeros(2), np.ones(2, dtype=bool), 50.0)
    np.testing.assert_array_equal(res.started, [0, 1])


def test_a_robot_adopts_the_earliest_start_time_it_hears():
    proto = _protocol(3, hops=9)
    view = _view([0, 0, 1, 1, 2, 2], [1, 2, 0, 2, 0, 1], [0] * 6, [40.0, 30.0, np.inf, np.inf, 35.0, 40.0])
    proto.update(view, np.zeros(3), np.ones(3, dtype=bool), 10.0)
    np.testing.assert_array_equal(proto.start_at_s, [30.0, np.inf, 35.0])


def test_a_late_order_starts_the_robot_at_once():
    proto = _protocol(3, hops=9)
    view = _view([0, 0], [1, 2], [0, 0], [12.0, np.inf])
    res = proto.update(view, np.zeros(3), np.ones(3, dtype=bool), 20.0)
    np.testing.assert_array_equal(res.started, [0])


# ----------------------------------------------------------------------------------- in a run
def _scenario(start: str, **run_kw) -> dict:
    return {"swarm": {"n_robots": 8}, "path": {"kind": "line", "length_m": 2000.0},
            "run": {"start": start, "max_time_s": 600.0, **run_kw}}


def test_a_flood_started_run_travels_and_reports_its_start():
    res = run(parse_scenario(_scenario("flood")), 3)
    m = res.metrics
    kinds = [k for _, k, _ in res.events]
    assert "start_order" in kinds and "all_started" in kinds
    assert m.arrived_fraction == 1.0
    assert m.start_skew_s >= 0.0
    assert 3.0 <= m.init_time_s <= 120.0


def test_the_flood_start_waits_for_the_count_the_oracle_does_not():
    oracle = run(parse_scenario(_scenario("oracle")), 3).metrics
    flood = run(parse_scenario(_scenario("flood")), 3).metrics
    assert oracle.start_skew_s == 0.0
    assert flood.init_time_s > oracle.init_time_s


def test_start_delay_moves_the_flood_start_by_that_much():
    a = run(parse_scenario(_scenario("flood", start_delay_s=2.0)), 3).metrics
    b = run(parse_scenario(_scenario("flood", start_delay_s=7.0)), 3).metrics
    assert b.init_time_s - a.init_time_s == pytest.approx(5.0, abs=0.5)
