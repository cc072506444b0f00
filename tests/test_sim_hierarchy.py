"""End-to-end runs with a leader (paper §III-B): hop indices over the simulated radio, eq. (7), stopping."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from netswarm.config import Scenario, parse_scenario
from netswarm.radio.packets import NO_HOP, Role
from netswarm.sim import RunResult, run


def _scenario(strategy: str, **tables: dict[str, Any]) -> Scenario:
    data: dict[str, Any] = {"name": "small_leader", "seed": 3, "swarm": {"n_robots": 7},
                            "path": {"kind": "line", "length_m": 1500.0},
                            "leader": {"strategy": strategy}, "run": {"max_time_s": 3000.0}}
    for table, values in tables.items():
        data.setdefault(table, {}).update(values)
    return parse_scenario(data)


class Steps:
    """Keeps every step's roles and hop indices."""

    def __init__(self) -> None:
        self.roles: list[np.ndarray] = []
        self.hops: list[np.ndarray] = []

    def medium_observer(self) -> None:
        return None

    def on_run_event(self, t_s: float, kind: str, data: dict[str, Any]) -> None:
        return None

    def on_table_changes(self, t_s: float, changes: Any) -> None:
        return None

    def on_step(self, snap: Any) -> None:
        self.roles.append(snap.role.copy())
        self.hops.append(snap.hop_index)

    def wants_steps(self) -> bool:
        return True


@pytest.fixture(scope="module")
def hierarchical() -> tuple[RunResult, Steps]:
    rec = Steps()
    return run(_scenario("hierarchical"), recorder=rec), rec


def test_hierarchical_run_arrives_whole_with_correct_indices(hierarchical):
    m = hierarchical[0].metrics
    assert m.strategy == "hierarchical"
    assert 0 <= m.leader_id < 7
    assert m.arrived_fraction == 1.0 and not m.timed_out
    assert m.member_loss == 0
    assert m.hop_correct_fraction > 0.95
    assert m.hop_settle_s <= 10.0
    assert m.lost_leader_max == 0 and m.hop_phantom_steps == 0
    assert 1 <= m.hop_index_max <= 6


def test_run_advertises_one_leader_and_finite_indices(hierarchical):
    result, rec = hierarchical
    leader = result.metrics.leader_id
    for roles in rec.roles:
        assert roles[leader] == Role.LEADER
        assert (np.delete(roles, leader) == Role.FOLLOWER).all()
    assert all(h[leader] == 0 for h in rec.hops)
    assert (rec.hops[-1] != NO_HOP).all()
    # Snapshots hold their own copy: the first step's indices are not the last step's array.
    assert rec.hops[0] is not rec.hops[-1]


def test_egalitarian_run_arrives_whole():
    m = run(_scenario("egalitarian")).metrics
    assert m.strategy == "egalitarian"
    assert m.arrived_fraction == 1.0 and m.member_loss == 0


def test_same_seed_gives_the_same_hierarchical_run(hierarchical):
    again = run(_scenario("hierarchical"))
    assert again.metrics.as_dict() == pytest.approx(hierarchical[0].metrics.as_dict(), nan_ok=True)
    np.testing.assert_array_equal(again.final_positions, hierarchical[0].final_positions)


def test_explicit_leader_id_is_used():
    m = run(_scenario("hierarchical", leader={"leader_id": 4}, run={"max_time_s": 30.0})).metrics
    assert m.leader_id == 4


def test_leaderless_run_reports_no_hierarchy():
    m = run(_scenario("leaderless", run={"max_time_s": 30.0})).metrics
    assert m.strategy == "leaderless" and m.leader_id == -1
    assert math.isnan(m.hop_correct_fraction) and math.isnan(m.hop_settle_s)
    assert m.hop_index_max == -1 and m.lost_leader_max == 0


def test_a_rejoining_leader_waits_for_a_failed_member_as_long_as_its_rejoin_wait_then_goes_on():
    # Robot 3 fails 60 s into travel. With rejoin the leader hears it go silent (10 s), waits 60 s more
    # for it, then leads the others on: they arrive later by about the wait, and the run repeats itself.
    fail = {"failures": [{"at_s": 60.0, "robots": [3]}]}
    rejoin = {"strategy": "hierarchical", "rejoin": "roster", "member_timeout_s": 10.0, "rejoin_wait_s": 60.0}
    plain = run(_scenario("hierarchical", faults=fail, run={"start": "oracle"}))
    waits = run(_scenario("hierarchical", faults=fail, leader=rejoin, run={"start": "oracle"}))
    again = run(_scenario("hierarchical", faults=fail, leader=rejoin, run={"start": "oracle"}))
    assert plain.metrics.arrived_fraction == waits.metrics.arrived_fraction == 1.0  # of the live robots
    delay = waits.metrics.travel_time_s - plain.metrics.travel_time_s
    assert 40.0 < delay < 100.0, delay
    assert waits.metrics.as_dict() == again.metrics.as_dict()
    # The wait is in the run's events: robot 3 went silent, and was given up a rejoin_wait_s later.
    rejoin = [(t, kind, data["robot"]) for t, kind, data in waits.events if kind.startswith("member_")]
    assert [(kind, robot) for _, kind, robot in rejoin] == [("member_silent", 3), ("member_given_up", 3)]
    assert rejoin[1][0] - rejoin[0][0] == pytest.approx(60.0, abs=1.0)
    assert not [e for e in plain.events if e[1].startswith("member_")]
