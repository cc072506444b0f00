"""Tests for netswarm.control.avoidance: the followers' virtual support force (Fig. 3(a)) and the leader's
boundary walk (Fig. 3(b), Algorithm 4.1), the latter driven by a simple kinematic loop x += v dt d."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from netswarm.config.obstacles import FollowPlane, HandRule, ObstaclesConfig, RejoinRule
from netswarm.control.avoidance import (
    FREE,
    BoundaryEvent,
    BoundaryParams,
    Following,
    apply_support_force,
    boundary_step,
    cancel_inward,
    project_to_free_cone,
    way_blocked,
)
from netswarm.geometry.obstacles import Box, Cylinder, Obstacles, Sphere

STEP_M = 10.0  # v dt: 20 m/s for 0.5 s, the defaults
CENTRE = np.array([2000.0, 0.0, 0.0])
CIRCLE = Obstacles((Cylinder(CENTRE, 300.0),))  # the paper's 600 m circle, across the line
LINE = np.array([[0.0, 0.0, 0.0], [5000.0, 0.0, 0.0]])


# ------------------------------------------------------------------------------ support force
def test_support_force_cancels_the_inward_part_only():
    f = np.array([[-3.0, 4.0, 0.0], [3.0, 4.0, 0.0], [-3.0, 4.0, 0.0]])
    n = np.array([[1.0, 0.0, 0.0]] * 3)
    out = cancel_inward(f, n, np.array([True, True, False]))
    np.testing.assert_allclose(out, [[0.0, 4.0, 0.0], [3.0, 4.0, 0.0], [-3.0, 4.0, 0.0]])


unit_vectors = st.tuples(*[st.floats(-1.0, 1.0)] * 3).filter(lambda v: math.hypot(*v) > 1e-3).map(
    lambda v: np.array(v) / math.hypot(*v))
forces = st.tuples(*[st.floats(-1e4, 1e4)] * 3).map(np.array)


@settings(max_examples=300, deadline=None)
@given(f=forces, n=unit_vectors)
def test_support_force_never_leaves_an_inward_component_and_keeps_the_tangential_one(f, n):
    out = cancel_inward(f[None], n[None], np.array([True]))[0]
    assert out @ n >= -1e-9 * (1.0 + np.linalg.norm(f))
    np.testing.assert_allclose(out - (out @ n) * n, f - (f @ n) * n, atol=1e-9 * (1.0 + np.linalg.norm(f)))
    if f @ n >= 0.0:
        np.testing.assert_array_equal(out, f)


def test_cone_projection_in_a_corridor_and_a_corner():
    corridor = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    np.testing.assert_allclose(project_to_free_cone(np.array([5.0, 3.0, 0.0]), corridor), [0.0, 3.0, 0.0])
    corner = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    np.testing.assert_allclose(project_to_free_cone(np.array([-1.0, -1.0, 2.0]), corner), [0.0, 0.0, 2.0])


@settings(max_examples=200, deadline=None)
@given(f=forces, normals=st.lists(unit_vectors, min_size=1, max_size=3),
       probes=st.lists(forces, min_size=5, max_size=5))
def test_cone_projection_is_feasible_and_no_feasible_vector_is_nearer(f, normals, probes):
    n = np.array(normals)
    out = project_to_free_cone(f, n)
    scale = 1.0 + np.linalg.norm(f)
    assert (n @ out >= -1e-9 * scale).all()
    for y in probes:
        if (n @ y >= 0.0).all():
            assert np.linalg.norm(out - f) <= np.linalg.norm(y - f) + 1e-7 * scale


def test_apply_support_force_acts_within_d_only_and_reports_the_support():
    pos = np.array([[1500.0, 0.0, 0.0], [1000.0, 0.0, 0.0], [1650.0, 0.0, 0.0]])  # 200, 700, 50 m away
    f = np.array([[10.0, 5.0, 0.0]] * 3)  # pushing toward the obstacle (+x) and sideways
    res = apply_support_force(f, pos, CIRCLE, 260.0)
    np.testing.assert_array_equal(res.active, [True, False, True])
    np.testing.assert_allclose(res.force, [[0.0, 5.0, 0.0], [10.0, 5.0, 0.0], [0.0, 5.0, 0.0]])
    np.testing.assert_allclose(res.support, res.force - f)


@settings(max_examples=100, deadline=None)
@given(x=st.floats(500.0, 3500.0), y=st.floats(-1500.0, 1500.0), f=forces)
def test_apply_support_force_has_no_inward_component_near_and_is_identity_far(x, y, f):
    obs = Obstacles((Cylinder(CENTRE, 300.0), Sphere(np.array([2000.0, 700.0, 0.0]), 200.0)))
    pos = np.array([[x, y, 0.0]])
    res = apply_support_force(f[None], pos, obs, 260.0)
    dist, normal = obs.query_all(pos)
    near = dist[0] <= 260.0
    if near.any():
        assert (normal[0, near] @ res.force[0] >= -1e-9 * (1.0 + np.linalg.norm(f))).all()
    else:
        np.testing.assert_array_equal(res.force[0], f)


def test_apply_support_force_without_obstacles_is_identity():
    f = np.ones((2, 3))
    res = apply_support_force(f, np.zeros((2, 3)), Obstacles(), 260.0)
    np.testing.assert_array_equal(res.force, f)
    assert not res.active.any()


# ------------------------------------------------------------------------------ leader's walk
def _params(**overrides: object) -> BoundaryParams:
    """The walk's settings of an ``[obstacles]`` table with ``overrides`` (3-D swarm)."""
    return BoundaryParams.from_config(ObstaclesConfig(**overrides))


def _walk(obstacles, waypoints, params, *, start=None, max_steps=3000, drift=None):
    """Kinematic loop: the boundary direction while following, else straight at the next waypoint.

    ``drift`` (m per step) is added to every move while following: the push of a walker's topology force
    out of its following plane, which the walk's proportional correction balances some metres out."""
    pos = np.array(waypoints[0] if start is None else start, dtype=float)
    state, idx = FREE, 1
    events, track = [], [pos.copy()]
    for _ in range(max_steps):
        step = boundary_step(state, pos, waypoints, idx, obstacles, params)
        state, idx = step.state, step.next_index
        if step.event is not None:
            events.append((step.event, step.point, idx))
        direction = step.direction
        if direction is None:
            to_goal = waypoints[idx] - pos
            if np.linalg.norm(to_goal) <= STEP_M:
                if idx == len(waypoints) - 1:
                    break
                idx += 1
                continue
            direction = to_goal / np.linalg.norm(to_goal)
        pos = pos + STEP_M * direction
        if drift is not None and isinstance(state, Following):
            pos = pos + np.asarray(drift, dtype=float)
        track.append(pos.copy())
    return np.array(track), events, idx


def test_leader_walks_round_a_circle_across_its_segment_and_resumes_at_v_beyond_it():
    track, events, _ = _walk(CIRCLE, LINE, _params())
    assert [e for e, _, _ in events] == [BoundaryEvent.HIT, BoundaryEvent.RESUME]
    u, v = events[0][1], events[1][1]
    assert np.linalg.norm(u - CENTRE) == pytest.approx(560.0, abs=STEP_M)  # U at D from the surface
    assert abs(v[1]) < 1e-6 and v[0] > CENTRE[0] + 300.0  # V on the segment, past the obstacle
    assert np.linalg.norm(v - CENTRE) == pytest.approx(560.0, abs=STEP_M)  # at the standoff again
    dist = CIRCLE.nearest(track).distance_m
    assert dist.min() > 250.0  # never inside, and the walk keeps about D from it
    assert np.linalg.norm(track[-1] - LINE[-1]) <= STEP_M


@pytest.mark.parametrize(("hand", "side"), [(HandRule.LEFT, -1.0), (HandRule.RIGHT, 1.0)])
def test_left_hand_rule_goes_counterclockwise_and_right_hand_clockwise(hand, side):
    track, _, _ = _walk(CIRCLE, LINE, _params(hand_rule=hand))
    beside = np.abs(track[:, 0] - CENTRE[0]) < 100.0  # abreast of the obstacle
    assert beside.any()
    assert (np.sign(track[beside, 1]) == side).all()


def test_shorter_hand_rule_passes_on_the_side_away_from_the_centre():
    obs = Obstacles((Cylinder(np.array([2000.0, 80.0, 0.0]), 300.0),))  # centre north of the line
    track, events, _ = _walk(obs, LINE, _params(hand_rule=HandRule.SHORTER))
    assert events[-1][0] is BoundaryEvent.RESUME
    beside = np.abs(track[:, 0] - 2000.0) < 100.0
    assert beside.any()
    assert (track[beside, 1] < 0.0).all()


def test_waypoint_inside_the_obstacle_is_skipped_after_coming_back_to_u():
    waypoints = np.array([[0.0, 0.0, 0.0], CENTRE, [5000.0, 0.0, 0.0]])  # P_{i+1} inside
    track, events, idx = _walk(CIRCLE, waypoints, _params(rejoin=RejoinRule.SEGMENT))
    kinds = [e for e, _, _ in events]
    assert kinds == [BoundaryEvent.HIT, BoundaryEvent.SKIP, BoundaryEvent.RESUME]
    u, back = events[0][1], events[1][1]
    assert np.linalg.norm(back - u) <= 0.1 * 260.0 + STEP_M  # the full loop came back to U
    assert events[1][2] == 2  # now heading for P_{i+2}
    assert events[2][1][0] > CENTRE[0] + 300.0 and abs(events[2][1][1]) < 1e-6
    assert CIRCLE.nearest(track).distance_m.min() > 250.0
    assert idx == 2


def test_loop_is_detected_when_the_walk_started_closer_than_the_standoff():
    # A temporary leader may take over already 100 m from the wall: its U is not on the walk's curve.
    waypoints = np.array([[0.0, 0.0, 0.0], CENTRE, [5000.0, 0.0, 0.0]])
    track, events, _ = _walk(CIRCLE, waypoints, _params(rejoin=RejoinRule.SEGMENT),
                             start=[1600.0, 0.0, 0.0])
    assert [e for e, _, _ in events] == [BoundaryEvent.HIT, BoundaryEvent.SKIP, BoundaryEvent.RESUME]
    assert CIRCLE.nearest(track).distance_m.min() > 99.0


def test_path_rejoin_skips_every_waypoint_inside_without_looping():
    dense = np.stack([np.linspace(0.0, 5000.0, 26), np.zeros(26), np.zeros(26)], axis=1)  # every 200 m
    track, events, _ = _walk(CIRCLE, dense, _params())
    assert [e for e, _, _ in events] == [BoundaryEvent.HIT, BoundaryEvent.RESUME]
    v, resume_idx = events[1][1], events[1][2]
    assert v[0] > 2300.0
    assert resume_idx == 13  # (2600, 0): the first waypoint at least D from the obstacle
    assert CIRCLE.nearest(track).distance_m.min() > 250.0


def test_destination_inside_the_obstacle_is_reported_unreachable():
    waypoints = np.array([[0.0, 0.0, 0.0], CENTRE])
    _, events, _ = _walk(CIRCLE, waypoints, _params(), max_steps=800)
    kinds = [e for e, _, _ in events]
    assert kinds[0] is BoundaryEvent.HIT
    assert BoundaryEvent.UNREACHABLE in kinds
    assert BoundaryEvent.RESUME not in kinds


def test_obstacle_beside_the_path_is_no_encounter():
    obs = Obstacles((Cylinder(np.array([2000.0, 400.0, 0.0]), 300.0),))  # 100 m from the line
    track, events, _ = _walk(obs, LINE, _params())
    assert events == []
    assert np.linalg.norm(track[-1] - LINE[-1]) <= STEP_M


def test_free_robot_without_obstacles_keeps_its_controller():
    step = boundary_step(FREE, np.zeros(3), LINE, 1, Obstacles(), _params())
    assert step.direction is None and step.next_index == 1 and step.event is None


def test_following_direction_is_unit_and_never_points_into_the_obstacle():
    state, pos = FREE, np.array([1400.0, 0.0, 0.0])
    for _ in range(300):
        step = boundary_step(state, pos, LINE, 1, CIRCLE, _params())
        state = step.state
        if step.direction is None:
            break
        assert np.linalg.norm(step.direction) == pytest.approx(1.0)
        _, n = CIRCLE.shapes[0].query(pos)
        assert step.direction @ n[0] >= -0.2  # at most a slight pull back to the standoff
        pos = pos + STEP_M * step.direction
        assert isinstance(state, Following)


# ------------------------------------------------------------------------------ 3-D
def test_sphere_head_on_is_passed_in_the_horizontal_plane():
    obs = Obstacles((Sphere(CENTRE, 300.0),))
    track, events, _ = _walk(obs, LINE, _params())
    assert [e for e, _, _ in events] == [BoundaryEvent.HIT, BoundaryEvent.RESUME]
    np.testing.assert_allclose(track[:, 2], 0.0, atol=1e-9)
    assert obs.nearest(track).distance_m.min() > 250.0


def test_sphere_above_the_line_is_passed_underneath_with_the_shorter_rule():
    obs = Obstacles((Sphere(CENTRE + np.array([0.0, 0.0, 50.0]), 300.0),))
    track, events, _ = _walk(obs, LINE, _params(hand_rule=HandRule.SHORTER))
    assert [e for e, _, _ in events] == [BoundaryEvent.HIT, BoundaryEvent.RESUME]
    assert track[:, 2].min() < -400.0 and track[:, 2].max() < 1.0
    np.testing.assert_allclose(track[:, 1], 0.0, atol=1e-9)  # stays in the vertical following plane
    assert obs.nearest(track).distance_m.min() > 240.0


def test_horizontal_following_plane_goes_round_a_sphere_above_the_line_not_under_it():
    obs = Obstacles((Sphere(CENTRE + np.array([0.0, 0.0, 50.0]), 300.0),))
    track, events, _ = _walk(obs, LINE, _params(follow_plane=FollowPlane.HORIZONTAL))
    assert [e for e, _, _ in events] == [BoundaryEvent.HIT, BoundaryEvent.RESUME]
    np.testing.assert_allclose(track[:, 2], 0.0, atol=1e-9)
    assert track[:, 1].min() < -400.0  # left-hand rule: round the south side
    assert obs.nearest(track).distance_m.min() > 240.0


def test_yawed_box_in_3d_is_walked_round_and_left_at_the_segment():
    obs = Obstacles((Box(CENTRE + np.array([0.0, 30.0, 0.0]), np.array([300.0, 200.0, 100.0]), 0.3),))
    line = np.array([[0.0, 0.0, 0.0], [5000.0, 0.0, 0.0]])
    track, events, _ = _walk(obs, line, _params())
    assert [e for e, _, _ in events] == [BoundaryEvent.HIT, BoundaryEvent.RESUME]
    v = events[1][1]
    assert abs(v[1]) < 1e-6 and abs(v[2]) < 1e-6
    assert obs.nearest(v[None]).distance_m[0] > 250.0
    assert obs.nearest(track).distance_m.min() > 240.0


def test_boundary_params_follow_the_obstacles_config():
    cfg = ObstaclesConfig(detection_range_m=200.0, hand_rule=HandRule.RIGHT, rejoin=RejoinRule.SEGMENT)
    p = BoundaryParams.from_config(cfg)
    assert p.standoff == 200.0 and p.loop_radius == pytest.approx(20.0)
    assert p.hand_rule is HandRule.RIGHT and p.rejoin is RejoinRule.SEGMENT
    assert not p.horizontal
    assert BoundaryParams.from_config(cfg, dimensions=2).horizontal
    assert BoundaryParams.from_config(ObstaclesConfig(follow_plane=FollowPlane.HORIZONTAL)).horizontal


# ------------------------------------------------------------------------------ 3-D walks that finish
def test_3d_walk_pushed_out_of_its_plane_still_finds_v_beyond_the_sphere():
    # Head-on the following plane is horizontal; a steady upward push holds the walk ~8 m above it, so
    # it never passes within rejoin_tolerance_m (5 m) of the line: it must find V where it crosses it.
    obs = Obstacles((Sphere(CENTRE, 300.0),))
    track, events, idx = _walk(obs, LINE, _params(), drift=[0.0, 0.0, 0.3])
    assert [e for e, _, _ in events] == [BoundaryEvent.HIT, BoundaryEvent.RESUME]
    v = events[1][1]
    assert v[0] > CENTRE[0] + 300.0 and np.linalg.norm(v[1:]) < 1e-6  # V on the line, past the sphere
    assert idx == 1
    assert obs.nearest(track).distance_m.min() > 240.0
    assert np.linalg.norm(track[-1] - LINE[-1]) <= STEP_M + 1e-6


def test_3d_return_to_u_does_not_skip_a_waypoint_far_outside_the_obstacle():
    # Coming back to U proves P_{i+1} inside only in 2-D. In 3-D, with P_{i+1} 2.7 km past the sphere,
    # a walk that comes back to U (V missed) keeps P_{i+1}: no skip to P_{i+2} (issue #13 skipped
    # waypoints 1.8 km from the sphere).
    obs = Obstacles((Sphere(CENTRE, 300.0),))
    waypoints = np.array([[0.0, 0.0, 0.0], [5000.0, 0.0, 0.0], [9000.0, 3000.0, 0.0]])
    u = np.array([1440.0, 0.0, 0.0])
    hit = boundary_step(FREE, u, waypoints, 1, obs, _params())
    assert hit.event is BoundaryEvent.HIT and hit.direction is not None
    # Round the sphere and back: the last move passes through U again, going the same way.
    state = replace(hit.state, left_hit=True, previous=u - 5.0 * hit.direction)
    back = boundary_step(state, u + 5.0 * hit.direction, waypoints, 1, obs, _params())
    assert back.event is BoundaryEvent.LOOP
    assert back.next_index == 1 and isinstance(back.state, Following) and back.state.target == 1


def test_2d_return_to_u_still_skips_the_waypoint():
    # The literal rule, in the plane: P_{i+1} must be inside (here it is the centre of the circle).
    waypoints = np.array([[0.0, 0.0, 0.0], CENTRE, [5000.0, 0.0, 0.0]])
    params = BoundaryParams.from_config(ObstaclesConfig(rejoin=RejoinRule.SEGMENT), dimensions=2)
    u = np.array([1440.0, 0.0, 0.0])
    hit = boundary_step(FREE, u, waypoints, 1, CIRCLE, params)
    assert hit.direction is not None
    state = replace(hit.state, left_hit=True, previous=u - 5.0 * hit.direction)
    back = boundary_step(state, u + 5.0 * hit.direction, waypoints, 1, CIRCLE, params)
    assert back.event is BoundaryEvent.SKIP and back.next_index == 2


def test_horizontal_walk_in_3d_keeps_u_altitude_and_meets_a_climbing_segment():
    # The segment climbs 600 m over 6 km; a walk held at P_i's altitude (z = 0) would never meet it again.
    line = np.array([[0.0, 0.0, 0.0], [6000.0, 0.0, 600.0]])
    obs = Obstacles((Sphere(np.array([3000.0, 0.0, 300.0]), 300.0),))
    track, events, _ = _walk(obs, line, _params(follow_plane=FollowPlane.HORIZONTAL))
    assert [e for e, _, _ in events] == [BoundaryEvent.HIT, BoundaryEvent.RESUME]
    u, v = events[0][1], events[1][1]
    walking = slice(int(np.argmin(np.linalg.norm(track - u, axis=1))),
                    int(np.argmin(np.linalg.norm(track - v, axis=1))))
    np.testing.assert_allclose(track[walking, 2], u[2], atol=1.0)  # round, at U's altitude
    assert v[0] > 3300.0 and np.linalg.norm(np.cross(v - line[0], line[1] - line[0])) < 1e-6
    assert obs.nearest(track).distance_m.min() > 240.0


def test_3d_skip_turns_the_following_plane_to_contain_the_new_line():
    # P_{i+1} inside a sphere on a bent 3-D polyline: after the loop the walk leaves on P_i P_{i+2}.
    centre = np.array([2000.0, 0.0, 200.0])
    obs = Obstacles((Sphere(centre, 300.0),))
    waypoints = np.array([[0.0, 0.0, 0.0], centre, [4000.0, 1000.0, 0.0]])
    track, events, idx = _walk(obs, waypoints, _params(rejoin=RejoinRule.SEGMENT), max_steps=5000)
    kinds = [e for e, _, _ in events]
    assert kinds == [BoundaryEvent.HIT, BoundaryEvent.SKIP, BoundaryEvent.RESUME]
    v = events[-1][1]
    line = waypoints[2] - waypoints[0]
    assert np.linalg.norm(np.cross(v - waypoints[0], line)) / np.linalg.norm(line) < 1e-6  # on P_i P_{i+2}
    assert idx == 2
    assert obs.nearest(track).distance_m.min() > 240.0


def test_3d_walk_round_a_bend_inside_the_obstacle_leaves_on_the_next_leg():
    # Campaign layout 30: the path bends at P_1, 17 m above a yawed box, and the next leg descends; the
    # plane of the leg into P_1 passes hundreds of metres from that leg. After the skip the walk must
    # turn to the leg that leaves the box, and find V on it (it used to loop for ever).
    box = Obstacles((Box(np.array([1551.0, -468.6, -9.5]), 0.5 * np.array([709.9, 267.0, 425.4]),
                         math.radians(53.2)),))
    waypoints = np.array([[0.0, 0.0, 0.0], [1338.4, -518.2, 183.4], [2665.7, 75.6, 4.4]])
    track, events, idx = _walk(box, waypoints, _params())
    assert [e for e, _, _ in events] == [BoundaryEvent.HIT, BoundaryEvent.SKIP, BoundaryEvent.RESUME]
    v = events[-1][1]
    leg = waypoints[2] - waypoints[1]
    assert np.linalg.norm(np.cross(v - waypoints[1], leg)) / np.linalg.norm(leg) < 1e-6  # on P_1 P_2
    assert idx == 2
    assert box.nearest(track).distance_m.min() > 240.0
    assert np.linalg.norm(track[-1] - waypoints[-1]) <= STEP_M


def test_3d_walk_round_an_unbounded_cylinder_stays_horizontal_and_comes_back():
    # Campaign layout 143's geometry: a 3-D polyline bending 45 m outside an infinite vertical cylinder.
    # A tilted following plane cuts the pillar in an ever longer ellipse; the walk must go round it
    # horizontally and rejoin the path beyond, never leaving the altitudes the path spans.
    obs = Obstacles((Cylinder(np.array([3738.0, -649.0, 54.0]), 288.0),))
    waypoints = np.array([[0.0, 0.0, 0.0], [1764.0, 71.0, 242.0], [4070.0, -687.0, 24.0],
                          [5494.0, 90.0, 346.0]])
    track, events, idx = _walk(obs, waypoints, _params(), max_steps=6000)
    kinds = [e for e, _, _ in events]
    assert kinds[0] is BoundaryEvent.HIT and kinds[-1] is BoundaryEvent.RESUME
    low, high = waypoints[:, 2].min(), waypoints[:, 2].max()
    assert low - 1.0 <= track[:, 2].min() and track[:, 2].max() <= high + 1.0
    assert idx == 3 and np.linalg.norm(track[-1] - waypoints[-1]) <= STEP_M
    assert obs.nearest(track).distance_m.min() > 240.0


# ------------------------------------------------------------------------------ local sensing
@pytest.mark.parametrize(("start_x", "whole", "local"), [(1400.0, True, False), (1550.0, True, True),
                                                         (2400.0, False, False)])
def test_local_sensing_sees_the_way_ahead_only_as_far_as_its_reach(start_x: float, whole: bool, local: bool):
    # The circle's near side is at x = 1700; the sensor reaches 260 m. From 1400 m the wall is 300 m
    # ahead: known to the whole-shape rule, unseen locally; from 1550 m it is in reach either way; from
    # 2400 m (past it) the way to 5000 m is clear either way.
    shape = CIRCLE.shapes[0]
    start, goal = np.array([start_x, 0.0, 0.0]), LINE[1]
    assert way_blocked(shape, start, goal, 260.0, False) is whole
    assert way_blocked(shape, start, goal, 260.0, False, sensing_range_m=260.0) is local


def test_local_sensing_judges_a_waypoint_by_its_standoff_only_within_reach():
    # A waypoint 100 m from the circle's wall (inside the 260 m standoff), straight ahead of a robot on
    # the far side: seen from 200 m, unseen from 600 m.
    shape = CIRCLE.shapes[0]
    goal = np.array([2400.0, 0.0, 0.0])
    for start_x, local in ((2600.0, True), (3000.0, False)):
        start = np.array([start_x, 0.0, 0.0])
        assert way_blocked(shape, start, goal, 260.0, False)
        assert way_blocked(shape, start, goal, 260.0, False, sensing_range_m=260.0) is local


def test_local_sensing_is_off_by_default_and_set_from_the_detection_range():
    assert BoundaryParams.from_config(ObstaclesConfig()).sensing_range_m is None
    local = BoundaryParams.from_config(ObstaclesConfig(sensing="local", detection_range_m=200.0))
    assert local.sensing_range_m == 200.0
