"""Tests for netswarm.experiments.obstacle_campaign: random layouts are valid and reproducible, and on
them (small swarms) every robot arrives, none is ever inside the obstacle and no member is lost."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from netswarm.config import parse_scenario
from netswarm.experiments.obstacle_campaign import (
    STRATEGIES,
    LayoutSpace,
    layout,
    report_markdown,
    run_one,
    scenario_for,
    succeeded,
)
from netswarm.geometry.obstacles import obstacles_from_config

# Small swarms on short paths: each run takes a few seconds.
SMALL = LayoutSpace(legs=(2, 2), leg_m=(1_200.0, 1_600.0), n_robots=(5, 5))


def test_a_layout_is_a_pure_function_of_the_campaign_seed_and_its_index():
    assert json.dumps(layout(13, 7)) == json.dumps(layout(13, 7))
    assert json.dumps(layout(13, 7)) != json.dumps(layout(13, 8))
    assert json.dumps(layout(13, 7)) != json.dumps(layout(14, 7))


def test_layouts_validate_and_keep_d_clear_of_source_and_destination():
    kinds, dims = set(), set()
    for index in range(60):
        lay = layout(5, index)
        sc = parse_scenario(scenario_for(lay, "leaderless"))
        points = np.asarray(lay["waypoints"])
        dist = obstacles_from_config(sc.obstacles.shapes).nearest(points[[0, -1]]).distance_m
        assert (dist >= sc.deployment_radius_m() + sc.obstacles.detection_range_m).all()
        assert 10 <= lay["n_robots"] <= 20
        kinds.add(lay["shape"]["kind"])
        dims.add(lay["dimensions"])
    assert kinds == {"sphere", "cylinder", "box"} and dims == {2, 3}


def test_report_lists_every_failure_with_its_layout():
    lay = layout(13, 3)
    rows = []
    for k, strategy in enumerate(STRATEGIES):
        sc = scenario_for(lay, strategy)
        rows.append({"status": "finished", "seed": lay["seed"], "scenario": sc, "extra": {},
                     "params": {"layout": 3, "strategy": strategy, "dimensions": lay["dimensions"],
                                "shape": lay["shape"], "n_robots": lay["n_robots"]},
                     "arrived_fraction": 1.0 if k == 0 else 0.5, "robots_inside_obstacle": 0,
                     "member_loss": 0, "timed_out": k == 1, "travel_time_s": 900.0,
                     "obstacle_efficiency": float("nan"), "obstacle_clearance_min_m": 250.0,
                     "wall_time_s": 1.0})
    text = report_markdown(rows, title="t", command="c")
    assert "1/1 (100.0 %)" in text and "0/1 (0.0 %)" in text
    assert f"**Failures: {len(STRATEGIES) - 1}**" in text and "arrived 0.50 (timed out)" in text
    assert json.dumps(lay["shape"], separators=(",", ":")) in text


@settings(max_examples=6)
@given(index=st.integers(0, 10**6), strategy=st.sampled_from(STRATEGIES))
def test_on_random_layouts_every_robot_arrives_none_enters_and_none_is_lost(index, strategy):
    lay = layout(13, index, SMALL)
    rec = run_one(scenario_for(lay, strategy, SMALL), lay["seed"])
    assert rec["robots_inside_obstacle"] == 0, lay
    assert rec["member_loss"] == 0, lay
    assert rec["arrived_fraction"] == 1.0, lay
    assert succeeded(rec)


@settings(max_examples=4)
@given(index=st.integers(0, 10**6))
def test_with_local_sensing_the_robust_leader_case_arrives_whole_on_random_layouts(index):
    # The organisation that met the target with local sensing (500 of 500 campaign layouts; the
    # leaderless swarm did not: docs/obstacle-results.md, "Local sensing").
    lay = layout(13, index, SMALL)
    scenario = scenario_for(lay, "hierarchical_robust", SMALL, sensing="local")
    assert scenario["obstacles"]["sensing"] == "local"
    rec = run_one(scenario, lay["seed"])
    assert succeeded(rec), lay


@pytest.mark.parametrize(("leader", "whole"), [
    ({"leader_attraction": "lower"}, False),
    ({"leader_attraction": "lower", "leader_wait": "stretch"}, True),
])
def test_a_stretch_paced_leader_keeps_the_swarm_it_outruns_after_a_walk(leader: dict[str, str],
                                                                          whole: bool) -> None:
    # Layout 76 (a 102 m sphere on a 2-D polyline, N = 13): the untethered leader walks round the sphere
    # and leaves its followers behind; paced by the longest link behind it, it brings all of them.
    lay = layout(13, 76)
    scenario = scenario_for(lay, "hierarchical")
    scenario["leader"].update(leader)
    scenario["run"]["max_time_s"] = 1500.0
    record = run_one(scenario, int(lay["seed"]))
    assert (record["member_loss"] == 0 and record["arrived_fraction"] == 1.0) is whole
