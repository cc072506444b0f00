"""Tests for netswarm.control.motion: waypoint advancement and the leaderless controller."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest

from netswarm.config import WaypointRule, parse_scenario
from netswarm.control.motion import LeaderlessController, advance_waypoints
from netswarm.geometry.paths import build_path
from netswarm.protocol.neighbours import TableView

# A straight course along +x with waypoints every 100 m.
WPS = np.array([[0.0, 0.0, 0.0], [100.0, 0.0, 0.0], [200.0, 0.0, 0.0], [300.0, 0.0, 0.0]])
RADIUS = 60.0


def _advance(pos, next_index, rule, waypoints=WPS, radius=RADIUS):
    return advance_waypoints(np.atleast_2d(np.asarray(pos, dtype=float)),
                             np.atleast_1d(np.asarray(next_index, dtype=np.int64)),
                             waypoints, rule=rule, radius_m=radius)


def _table(owner=(), neighbour=(), position=(), arrived=()) -> TableView:
    k = len(owner)
    return TableView(
        owner=np.asarray(owner, dtype=np.int64),
        neighbour=np.asarray(neighbour, dtype=np.int64),
        position=np.asarray(position, dtype=float).reshape(k, 3),
        heard_at_s=np.zeros(k),
        sent_at_s=np.zeros(k),
        seq=np.zeros(k, dtype=np.int64),
        role=np.zeros(k, dtype=np.int64),
        hop_index=np.full(k, -1, dtype=np.int64),
        arrived=np.asarray(arrived, dtype=bool).reshape(k),
    )


def _controller(n: int, waypoints, **motion: Any) -> LeaderlessController:
    scenario = parse_scenario({
        "swarm": {"n_robots": n},
        "path": {"kind": "polyline", "waypoints": [list(map(float, w)) for w in waypoints]},
        "motion": motion,
    })
    return LeaderlessController(scenario, build_path(scenario.path))


# ----------------------------------------------------------------------------- advance_waypoints
def test_radius_rule_advances_inside_radius():
    np.testing.assert_array_equal(_advance([100.0 - 50.0, 0.0, 0.0], 1, WaypointRule.RADIUS), [2])


def test_radius_rule_does_not_advance_outside_radius():
    # 70 m from P_1 (abreast of it): not visited under the literal rule
    np.testing.assert_array_equal(_advance([100.0, 70.0, 0.0], 1, WaypointRule.RADIUS), [1])


def test_radius_rule_does_not_advance_beyond_plane_but_outside_radius():
    np.testing.assert_array_equal(_advance([130.0, 500.0, 0.0], 1, WaypointRule.RADIUS), [1])


def test_passed_rule_advances_abreast_of_waypoint():
    np.testing.assert_array_equal(_advance([100.0, 70.0, 0.0], 1, WaypointRule.PASSED), [2])


def test_passed_rule_advances_beyond_perpendicular_plane():
    np.testing.assert_array_equal(_advance([130.0, 500.0, 0.0], 1, WaypointRule.PASSED), [2])


def test_passed_rule_advances_within_radius_of_plane():
    # 50 m short of the plane through P_1, far off to the side: within radius of the plane
    np.testing.assert_array_equal(_advance([50.0, 300.0, 0.0], 1, WaypointRule.PASSED), [2])


def test_passed_rule_does_not_advance_short_of_plane_by_more_than_radius():
    np.testing.assert_array_equal(_advance([30.0, 300.0, 0.0], 1, WaypointRule.PASSED), [1])


@pytest.mark.parametrize("rule", list(WaypointRule))
def test_advance_never_goes_past_last_waypoint(rule: WaypointRule):
    last = WPS.shape[0] - 1
    np.testing.assert_array_equal(_advance([5000.0, 0.0, 0.0], 1, rule, radius=1e6), [last])
    np.testing.assert_array_equal(_advance([300.0, 0.0, 0.0], last, rule), [last])


def test_passed_rule_skips_several_waypoints_in_one_call():
    np.testing.assert_array_equal(_advance([250.0, 0.0, 0.0], 1, WaypointRule.PASSED), [3])


def test_radius_rule_skips_several_close_waypoints_in_one_call():
    wps = np.array([[0.0, 0, 0], [10.0, 0, 0], [20.0, 0, 0], [30.0, 0, 0], [1000.0, 0, 0]])
    np.testing.assert_array_equal(_advance([20.0, 0.0, 0.0], 1, WaypointRule.RADIUS, waypoints=wps), [4])


def test_advance_handles_robots_independently_and_does_not_mutate_input():
    pos = np.array([[50.0, 0.0, 0.0], [0.0, 0.0, 0.0], [250.0, 0.0, 0.0]])
    idx = np.array([1, 1, 1], dtype=np.int64)
    out = advance_waypoints(pos, idx, WPS, rule=WaypointRule.RADIUS, radius_m=RADIUS)
    np.testing.assert_array_equal(out, [2, 1, 1])
    np.testing.assert_array_equal(idx, [1, 1, 1])


# ---------------------------------------------------------------------------- LeaderlessController
LONG = [[0, 0, 0], [1000, 0, 0], [2000, 0, 0], [3000, 0, 0]]
ALL = np.ones(1, dtype=bool)


def test_robot_with_empty_table_moves_toward_next_waypoint_below_vmax():
    ctl = _controller(1, LONG)
    believed = np.array([[0.0, 0.0, 0.0]])
    out = ctl.step(believed, _table(), travelling=True, active=ALL)
    v = out.velocity[0]
    speed = float(np.linalg.norm(v))
    assert 0.0 < speed < ctl.cfg.motion.v_max_mps
    np.testing.assert_allclose(v / speed, [1.0, 0.0, 0.0], atol=1e-12)
    # F_G is capped at 100 m, beta_G = beta_T = 1/2 and F_T = 0, so |F_RS| = 50 m and s = 40 m
    assert speed == pytest.approx(math.atan(50.0 / 40.0) * 2.0 / math.pi * 20.0)
    assert out.newly_arrived.shape == (0,)


def test_robot_off_the_path_heads_toward_its_next_waypoint_with_full_lateral_gain():
    ctl = _controller(1, LONG, lateral_gain=1.0, guidance_cap_m=None)
    believed = np.array([[600.0, 800.0, 0.0]])
    out = ctl.step(believed, _table(), travelling=True, active=ALL)
    v = out.velocity[0]
    to_wp = np.array([1000.0, 0.0, 0.0]) - believed[0]
    np.testing.assert_allclose(v / np.linalg.norm(v), to_wp / np.linalg.norm(to_wp), atol=1e-12)
    assert np.linalg.norm(v) < ctl.cfg.motion.v_max_mps


def test_arrived_robot_has_zero_velocity():
    ctl = _controller(2, LONG)
    ctl.arrived[0] = True
    believed = np.array([[0.0, 0.0, 0.0], [0.0, 100.0, 0.0]])
    out = ctl.step(believed, _table(), travelling=True, active=np.ones(2, dtype=bool))
    np.testing.assert_array_equal(out.velocity[0], np.zeros(3))
    assert np.linalg.norm(out.velocity[1]) > 0.0


def test_inactive_robot_has_zero_velocity():
    ctl = _controller(2, LONG)
    believed = np.array([[0.0, 0.0, 0.0], [0.0, 100.0, 0.0]])
    out = ctl.step(believed, _table(), travelling=True, active=np.array([True, False]))
    np.testing.assert_array_equal(out.velocity[1], np.zeros(3))
    assert np.linalg.norm(out.velocity[0]) > 0.0


@pytest.mark.parametrize("rule", list(WaypointRule))
def test_robot_on_last_leg_within_arrival_radius_becomes_arrived(rule: WaypointRule):
    ctl = _controller(1, [[0, 0, 0], [1000, 0, 0]], waypoint_rule=rule.value, arrival_radius_m=30.0)
    assert ctl.next_waypoint[0] == 1  # a two-point path starts on its last leg
    out = ctl.step(np.array([[980.0, 0.0, 0.0]]), _table(), travelling=True, active=ALL)
    np.testing.assert_array_equal(out.newly_arrived, [0])
    assert ctl.arrived[0]
    np.testing.assert_array_equal(out.velocity[0], np.zeros(3))


def test_robot_on_last_leg_outside_arrival_radius_keeps_moving():
    ctl = _controller(1, [[0, 0, 0], [1000, 0, 0]], waypoint_rule="radius", arrival_radius_m=30.0)
    out = ctl.step(np.array([[960.0, 0.0, 0.0]]), _table(), travelling=True, active=ALL)
    assert out.newly_arrived.shape == (0,)
    assert not ctl.arrived[0]
    assert np.linalg.norm(out.velocity[0]) > 0.0


def test_robot_near_destination_but_not_on_last_leg_is_not_arrived():
    # a loop: the destination lies right next to the source, but the robot has the whole loop ahead
    loop = [[0, 0, 0], [1000, 0, 0], [1000, 1000, 0], [0, 1000, 0], [0, 20, 0]]
    ctl = _controller(1, loop, waypoint_rule="radius", arrival_radius_m=30.0)
    out = ctl.step(np.array([[0.0, 0.0, 0.0]]), _table(), travelling=True, active=ALL)
    assert out.newly_arrived.shape == (0,)
    assert not ctl.arrived[0]


def test_robot_does_not_arrive_during_initialisation():
    ctl = _controller(1, [[0, 0, 0], [1000, 0, 0]], arrival_radius_m=30.0)
    out = ctl.step(np.array([[1000.0, 0.0, 0.0]]), _table(), travelling=False, active=ALL)
    assert out.newly_arrived.shape == (0,)
    assert not ctl.arrived[0]


def test_robot_hearing_arrived_neighbour_within_rd_stops():
    ctl = _controller(2, LONG)
    believed = np.array([[0.0, 0.0, 0.0], [5000.0, 0.0, 0.0]])
    view = _table(owner=[0], neighbour=[1], position=[[200.0, 0.0, 0.0]], arrived=[True])
    out = ctl.step(believed, view, travelling=True, active=np.ones(2, dtype=bool))
    assert 0 in out.newly_arrived.tolist()
    assert ctl.arrived[0]
    np.testing.assert_array_equal(out.velocity[0], np.zeros(3))


def test_robot_hearing_arrived_neighbour_beyond_rd_keeps_moving():
    ctl = _controller(2, LONG)
    believed = np.array([[0.0, 0.0, 0.0], [0.0, 100.0, 0.0]])
    view = _table(owner=[0], neighbour=[1], position=[[280.0, 0.0, 0.0]], arrived=[True])
    out = ctl.step(believed, view, travelling=True, active=np.ones(2, dtype=bool))
    assert 0 not in out.newly_arrived.tolist()
    assert not ctl.arrived[0]
    assert np.linalg.norm(out.velocity[0]) > 0.0


def test_robot_hearing_moving_neighbour_within_rd_keeps_moving():
    ctl = _controller(2, LONG)
    believed = np.array([[0.0, 0.0, 0.0], [0.0, 100.0, 0.0]])
    view = _table(owner=[0], neighbour=[1], position=[[200.0, 0.0, 0.0]], arrived=[False])
    out = ctl.step(believed, view, travelling=True, active=np.ones(2, dtype=bool))
    assert out.newly_arrived.shape == (0,)
    assert np.linalg.norm(out.velocity[0]) > 0.0


def test_stop_distance_overrides_rd_for_arrived_neighbours():
    ctl = _controller(2, LONG, stop_distance_m=100.0)
    believed = np.array([[0.0, 0.0, 0.0], [0.0, 100.0, 0.0]])
    view = _table(owner=[0], neighbour=[1], position=[[200.0, 0.0, 0.0]], arrived=[True])
    out = ctl.step(believed, view, travelling=True, active=np.ones(2, dtype=bool))
    assert not ctl.arrived[0]
    assert np.linalg.norm(out.velocity[0]) > 0.0


def test_close_neighbour_in_table_pushes_robot_away_during_initialisation():
    ctl = _controller(2, LONG)
    believed = np.array([[0.0, 0.0, 0.0], [0.0, 100.0, 0.0]])
    view = _table(owner=[0], neighbour=[1], position=[[0.0, 100.0, 0.0]], arrived=[False])
    out = ctl.step(believed, view, travelling=False, active=np.ones(2, dtype=bool))
    assert out.velocity[0][1] < 0.0  # away from the neighbour
    assert out.velocity[0][0] == pytest.approx(0.0)  # no guidance before travel
    np.testing.assert_array_equal(out.velocity[1], np.zeros(3))  # robot 1 hears nobody


def test_two_dimensional_swarm_gets_no_vertical_velocity():
    ctl = _controller(2, LONG)
    believed = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    view = _table(owner=[0], neighbour=[1], position=[[100.0, 0.0, 50.0]], arrived=[False])
    out = ctl.step(believed, view, travelling=True, active=np.ones(2, dtype=bool))
    np.testing.assert_array_equal(out.velocity[:, 2], [0.0, 0.0])


def test_passed_rule_arrives_abreast_of_destination_but_radius_rule_does_not():
    believed = np.array([[1000.0, 200.0, 0.0]])
    passed = _controller(1, [[0, 0, 0], [1000, 0, 0]], waypoint_rule="passed", arrival_radius_m=30.0)
    radius = _controller(1, [[0, 0, 0], [1000, 0, 0]], waypoint_rule="radius", arrival_radius_m=30.0)
    passed.step(believed, _table(), travelling=True, active=ALL)
    radius.step(believed, _table(), travelling=True, active=ALL)
    assert passed.arrived[0]
    assert not radius.arrived[0]
