"""Obstacles in whole runs (netswarm.sim with control.obstacle_motion and protocol.election): a swarm
meeting a circular obstacle on its path goes round it, whole, without entering it."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from netswarm.config import ScenarioError, parse_scenario
from netswarm.record.recorder import NullRecorder
from netswarm.sim import RunResult, run


def _scenario(strategy: str = "leaderless", n: int = 5, **extra: Any):
    data: dict[str, Any] = {
        "name": "obstacle", "seed": 1, "swarm": {"n_robots": n},
        "path": {"kind": "line", "length_m": 4000.0},
        "obstacles": {"shapes": [{"kind": "cylinder", "centre": [2000.0, 0.0, 0.0], "radius_m": 300.0}]},
        "leader": {"strategy": strategy},
    }
    data.update(extra)
    return parse_scenario(data)


class Events(NullRecorder):
    def __init__(self) -> None:
        self.events: list[tuple[float, str, dict[str, Any]]] = []
        self.roles: list[np.ndarray] = []

    def on_run_event(self, t_s: float, kind: str, data: dict[str, Any]) -> None:
        self.events.append((t_s, kind, data))

    def wants_steps(self) -> bool:
        return True

    def on_step(self, snap: Any) -> None:
        self.roles.append(snap.role.copy())

    def kinds(self) -> list[str]:
        return [k for _, k, _ in self.events]


@pytest.fixture(scope="module")
def leaderless() -> tuple[RunResult, Events]:
    rec = Events()
    return run(_scenario(), recorder=rec), rec


def test_leaderless_swarm_goes_round_the_obstacle_whole_and_arrives(leaderless) -> None:
    result, _ = leaderless
    m = result.metrics
    assert m.robots_inside_obstacle == 0
    assert m.obstacle_clearance_min_m > 0.0
    assert m.member_loss == 0
    assert m.arrived_fraction == 1.0
    assert m.bypasses == 1
    assert 0.0 < m.obstacle_efficiency <= 1.5


def test_topology_stability_over_the_bypass_is_reported_beside_the_whole_run_one(leaderless) -> None:
    m = leaderless[0].metrics
    assert 0.0 <= m.topology_stability_bypass <= 1.0
    assert m.topology_stability_bypass != m.topology_stability  # other rounds: not the same mean


def test_leaderless_swarm_elects_one_temporary_leader_and_returns_to_leaderless(leaderless) -> None:
    result, rec = leaderless
    kinds = rec.kinds()
    assert kinds.count("claim") == result.metrics.election_claims >= 1
    assert result.metrics.election_competing_max == 1
    # The walk starts at U and ends at V, then the leader's release reaches every robot.
    assert kinds.index("walk_hit") < kinds.index("walk_resume") < kinds.index("release")
    assert kinds.count("release") == 5
    assert result.metrics.election_converge_s >= 0.0
    assert result.metrics.election_return_s >= 0.0
    leaders_seen = [set(np.flatnonzero(r == 1).tolist()) for r in rec.roles]
    assert max(len(s) for s in leaders_seen) == 1
    assert (rec.roles[-1] == 0).all()  # everyone leaderless again at the end


def test_hierarchical_leader_walks_round_and_followers_never_enter() -> None:
    rec = Events()
    result = run(_scenario("hierarchical", run={"max_time_s": 2500.0}), recorder=rec)
    assert "walk_hit" in rec.kinds() and "walk_resume" in rec.kinds()
    assert "claim" not in rec.kinds()  # a swarm with a leader needs no election
    assert result.metrics.robots_inside_obstacle == 0
    assert result.metrics.member_loss == 0


def test_lossy_channel_still_elects_and_bypasses_without_entering() -> None:
    sc = _scenario(radio={"loss": [{"kind": "bernoulli", "p": 0.1}],
                          "latency": {"kind": "constant", "delay_s": 0.05}})
    m = run(sc, seed=2).metrics
    assert m.robots_inside_obstacle == 0
    assert m.member_loss == 0
    assert m.arrived_fraction == 1.0
    assert m.election_claims >= 1


def test_obstacle_covering_the_source_is_rejected_clearly() -> None:
    with pytest.raises(ScenarioError, match=r"^obstacles\.shapes\.0: covers the source"):
        parse_scenario({"obstacles": {"shapes": [{"kind": "sphere", "centre": [100.0, 0.0, 0.0],
                                                  "radius_m": 50.0}]}})


def test_runs_without_obstacles_report_no_obstacle_metrics() -> None:
    m = run(parse_scenario({"name": "plain", "swarm": {"n_robots": 4},
                            "path": {"kind": "line", "length_m": 1500.0}}), seed=1).metrics
    assert m.bypasses == 0 and m.election_claims == 0 and m.robots_inside_obstacle == 0
    assert np.isnan(m.topology_stability_bypass)


@pytest.mark.parametrize("shape", [
    {"kind": "sphere", "centre": [1200.0, 0.0, 0.0], "radius_m": 200.0},
    {"kind": "box", "centre": [1200.0, 0.0, 0.0], "size_m": [300.0, 400.0, 400.0]},
], ids=lambda s: s["kind"])
def test_bypass_of_a_sphere_or_box_counts_but_has_no_circle_efficiency(shape: dict[str, Any]) -> None:
    sc = _scenario(n=4, path={"kind": "line", "length_m": 2400.0}, obstacles={"shapes": [shape]})
    rec = Events()
    m = run(sc, recorder=rec).metrics
    assert "walk_resume" in rec.kinds()
    assert m.arrived_fraction == 1.0 and m.robots_inside_obstacle == 0
    assert m.bypasses == 1
    assert np.isnan(m.obstacle_efficiency) and np.isnan(m.obstacle_efficiency_swarm)
