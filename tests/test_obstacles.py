"""Tests for netswarm.geometry.obstacles and netswarm.config.obstacles: exact distances and normals per
shape, their invariants (hypothesis), segment hits, the E_oa helpers of eqs. (10)-(11), and the schema."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from netswarm.config.obstacles import (
    BoxObstacle,
    CylinderObstacle,
    HandRule,
    ObstaclesConfig,
    SphereObstacle,
    check_obstacles,
)
from netswarm.geometry.obstacles import (
    Box,
    Cylinder,
    Obstacles,
    Shape,
    Sphere,
    bypass_angle_rad,
    circle_bypass_length_m,
    obstacle_avoidance_efficiency,
    obstacles_from_config,
    segment_entry,
)


def _q(shape: Shape, point):
    d, n = shape.query(np.array([point], dtype=float))
    return float(d[0]), n[0]


# ------------------------------------------------------------------------------ hand-computed values
def test_sphere_distance_and_normal_outside_and_inside():
    s = Sphere(np.array([1.0, 2.0, 3.0]), 2.0)
    d, n = _q(s, [4.0, 6.0, 3.0])
    assert d == pytest.approx(3.0)
    np.testing.assert_allclose(n, [0.6, 0.8, 0.0])
    d, n = _q(s, [1.0, 2.0, 3.5])
    assert d == pytest.approx(-1.5)
    np.testing.assert_allclose(n, [0.0, 0.0, 1.0])


def test_sphere_centre_gets_a_unit_normal():
    d, n = _q(Sphere(np.zeros(3), 2.0), [0.0, 0.0, 0.0])
    assert d == pytest.approx(-2.0)
    assert np.linalg.norm(n) == pytest.approx(1.0)


def test_infinite_cylinder_ignores_altitude():
    c = Cylinder(np.array([0.0, 0.0, 0.0]), 300.0)
    d, n = _q(c, [600.0, 0.0, 1234.0])
    assert d == pytest.approx(300.0)
    np.testing.assert_allclose(n, [1.0, 0.0, 0.0])
    d, n = _q(c, [0.0, -100.0, -50.0])
    assert d == pytest.approx(-200.0)
    np.testing.assert_allclose(n, [0.0, -1.0, 0.0])


def test_capped_cylinder_rim_cap_and_inside_faces():
    c = Cylinder(np.array([0.0, 0.0, 0.0]), 10.0, 0.0, 100.0)
    d, n = _q(c, [20.0, 0.0, 150.0])  # beyond the rim: 10 m out radially, 50 m above
    assert d == pytest.approx(math.hypot(10.0, 50.0))
    np.testing.assert_allclose(n, np.array([10.0, 0.0, 50.0]) / math.hypot(10.0, 50.0))
    d, n = _q(c, [0.0, 3.0, 110.0])
    assert d == pytest.approx(10.0)
    np.testing.assert_allclose(n, [0.0, 0.0, 1.0])
    d, n = _q(c, [2.0, 0.0, 95.0])  # inside, nearer the top cap (5 m) than the wall (8 m)
    assert d == pytest.approx(-5.0)
    np.testing.assert_allclose(n, [0.0, 0.0, 1.0])
    d, n = _q(c, [8.0, 0.0, 50.0])  # inside, nearer the wall
    assert d == pytest.approx(-2.0)
    np.testing.assert_allclose(n, [1.0, 0.0, 0.0])
    d, n = _q(c, [0.0, 0.0, -4.0])
    assert d == pytest.approx(4.0)
    np.testing.assert_allclose(n, [0.0, 0.0, -1.0])


def test_box_face_edge_corner_and_inside():
    b = Box(np.zeros(3), np.array([1.0, 2.0, 3.0]))
    d, n = _q(b, [3.0, 0.0, 0.0])
    assert d == pytest.approx(2.0)
    np.testing.assert_allclose(n, [1.0, 0.0, 0.0])
    d, n = _q(b, [2.0, 3.0, 0.0])
    assert d == pytest.approx(math.sqrt(2.0))
    np.testing.assert_allclose(n, np.array([1.0, 1.0, 0.0]) / math.sqrt(2.0))
    d, n = _q(b, [-2.0, -3.0, -4.0])
    assert d == pytest.approx(math.sqrt(3.0))
    np.testing.assert_allclose(n, -np.ones(3) / math.sqrt(3.0))
    d, n = _q(b, [0.5, 0.0, 0.0])
    assert d == pytest.approx(-0.5)
    np.testing.assert_allclose(n, [1.0, 0.0, 0.0])


def test_box_yawed_by_90_degrees_swaps_its_horizontal_extents():
    b = Box(np.array([10.0, 0.0, 0.0]), np.array([1.0, 2.0, 3.0]), math.pi / 2)
    d, n = _q(b, [13.0, 0.0, 0.0])  # its 2 m half extent now lies along world x
    assert d == pytest.approx(1.0)
    np.testing.assert_allclose(n, [1.0, 0.0, 0.0], atol=1e-12)
    d, n = _q(b, [10.0, 3.0, 0.0])
    assert d == pytest.approx(2.0)
    np.testing.assert_allclose(n, [0.0, 1.0, 0.0], atol=1e-12)


def test_nearest_obstacle_index_distance_and_normal():
    obs = Obstacles((Sphere(np.array([0.0, 0.0, 0.0]), 1.0), Sphere(np.array([10.0, 0.0, 0.0]), 1.0)))
    near = obs.nearest(np.array([[2.0, 0.0, 0.0], [7.0, 0.0, 0.0]]))
    np.testing.assert_array_equal(near.index, [0, 1])
    np.testing.assert_allclose(near.distance_m, [1.0, 2.0])
    np.testing.assert_allclose(near.normal, [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])


# ------------------------------------------------------------------------------ segment hits


@pytest.mark.parametrize(("start", "end", "expected"), [
    ((-3.0, 2.0, 0.0), (3.0, 2.0, 0.0), None),   # passes beside
    ((-3.0, 0.0, 0.0), (-2.0, 0.0, 0.0), None),  # stops short
    ((0.5, 0.0, 0.0), (3.0, 0.0, 0.0), 0.0),     # starts inside
    ((-3.0, 1.0, 0.0), (3.0, 1.0, 0.0), 0.5),    # grazes: touching counts
])
def test_segment_entry_parameter_on_sphere(start, end, expected):
    t = segment_entry(Sphere(np.zeros(3), 1.0), np.array([start]), np.array([end]))[0]
    if expected is None:
        assert np.isnan(t)
    else:
        assert t == pytest.approx(expected, abs=1e-9)


def test_segment_over_a_capped_cylinder_misses_and_one_dropping_onto_it_hits_the_cap():
    c = Cylinder(np.zeros(3), 10.0, 0.0, 100.0)
    assert np.isnan(segment_entry(c, np.array([[-50.0, 0.0, 120.0]]), np.array([[50.0, 0.0, 120.0]]))[0])
    t = segment_entry(c, np.array([[0.0, 0.0, 200.0]]), np.array([[0.0, 0.0, 0.0]]))[0]
    assert t == pytest.approx(0.5)


def test_segment_against_yawed_box_hits_its_rotated_face():
    b = Box(np.zeros(3), np.array([1.0, 2.0, 3.0]), math.pi / 2)  # world x half extent is 2
    t = segment_entry(b, np.array([[-4.0, 0.0, 0.0]]), np.array([[4.0, 0.0, 0.0]]))[0]
    assert t == pytest.approx(0.25)
    assert np.isnan(segment_entry(b, np.array([[-4.0, 1.5, 0.0]]), np.array([[4.0, 1.5, 0.0]]))[0])


# ------------------------------------------------------------------------------ invariants (hypothesis)
coord = st.floats(-50.0, 50.0, allow_nan=False)
size = st.floats(0.5, 20.0, allow_nan=False)
points3 = st.tuples(coord, coord, coord)


@st.composite
def shapes(draw: st.DrawFn) -> Shape:
    centre = np.array(draw(points3))
    kind = draw(st.sampled_from(["sphere", "cylinder", "capped", "box"]))
    if kind == "sphere":
        return Sphere(centre, draw(size))
    if kind == "cylinder":
        return Cylinder(centre, draw(size))
    if kind == "capped":
        lo = draw(st.floats(-30.0, 10.0))
        return Cylinder(centre, draw(size), lo, lo + draw(size))
    return Box(centre, np.array([draw(size), draw(size), draw(size)]), draw(st.floats(-3.2, 3.2)))


def test_normal_is_unit_a_hair_from_a_spheres_centre_or_a_cylinders_axis() -> None:
    # hypothesis found it: 8e-160 m from the centre the offset's squared length is subnormal.
    for shape in (Sphere(np.array([0.0, 0.0, 0.0]), 10.0), Cylinder(np.array([0.0, 0.0, 0.0]), 10.0)):
        for off in (8e-160, 1e-300, 1e-12):
            _, n = _q(shape, (off, 0.0, off))
            assert np.linalg.norm(n) == pytest.approx(1.0, rel=1e-12)


@settings(max_examples=200, deadline=None)
@given(shape=shapes(), p=points3)
def test_normal_is_unit_and_stepping_back_lands_on_the_surface(shape, p):
    d, n = _q(shape, p)
    assert np.linalg.norm(n) == pytest.approx(1.0)
    foot = np.asarray(p) - d * n
    d_foot, _ = _q(shape, foot)
    assert abs(d_foot) <= 1e-9 * max(1.0, abs(d)) + 1e-9


@settings(max_examples=200, deadline=None)
@given(shape=shapes(), p=points3, q=points3)
def test_signed_distance_is_1_lipschitz(shape, p, q):
    dp, _ = _q(shape, p)
    dq, _ = _q(shape, q)
    assert abs(dp - dq) <= math.dist(p, q) + 1e-9


@settings(max_examples=200, deadline=None)
@given(shape=shapes(), p=points3)
def test_outside_the_distance_grows_at_unit_rate_along_the_normal(shape, p):
    d, n = _q(shape, p)
    if d > 1e-3:
        d_out, _ = _q(shape, np.asarray(p) + 0.5 * n)
        assert d_out == pytest.approx(d + 0.5, abs=1e-9)


@settings(max_examples=150, deadline=None)
@given(shape=shapes(), a=points3, b=points3)
def test_segment_entry_agrees_with_sampled_distances(shape, a, b):
    a_, b_ = np.array(a), np.array(b)
    t = segment_entry(shape, a_[None], b_[None])[0]
    ts = np.linspace(0.0, 1.0, 201)
    d, _ = shape.query(a_ + ts[:, None] * (b_ - a_))
    if np.isnan(t):
        assert (d > -1e-9).all()
    else:
        d_hit, _ = _q(shape, a_ + t * (b_ - a_))
        assert d_hit <= 1e-7
        assert (d[ts < t - 1e-9] > -1e-7).all()  # nothing inside before the first hit


# ------------------------------------------------------------------------------ eqs. (10)-(11)
def test_efficiency_is_arc_on_offset_circle_over_travel():
    # R_obs = 300, D = 260, half way round (theta = pi), mean travel 2000 m: pi * 560 / 2000.
    assert circle_bypass_length_m(300.0, 260.0, math.pi) == pytest.approx(560.0 * math.pi)
    assert obstacle_avoidance_efficiency(300.0, 260.0, math.pi, 2000.0) == pytest.approx(0.87964594, 1e-7)


def test_efficiency_rejects_non_positive_travel():
    with pytest.raises(ValueError, match="travel_m"):
        obstacle_avoidance_efficiency(300.0, 260.0, 1.0, 0.0)


def test_bypass_angle_smaller_counterclockwise_and_clockwise():
    c = np.array([5.0, 5.0, 0.0])
    u, v = c + np.array([-1.0, 0.0, 0.0]), c + np.array([0.0, -1.0, 0.0])  # west to south
    assert bypass_angle_rad(c, u, v) == pytest.approx(math.pi / 2)
    assert bypass_angle_rad(c, u, v, counterclockwise=True) == pytest.approx(math.pi / 2)
    assert bypass_angle_rad(c, u, v, counterclockwise=False) == pytest.approx(3 * math.pi / 2)
    east = np.array([560.0, 0.0, 0.0])
    assert bypass_angle_rad(c, c - east, c + east) == pytest.approx(math.pi)


# ------------------------------------------------------------------------------ schema
def test_obstacles_config_parses_each_kind_by_discriminator():
    cfg = ObstaclesConfig.model_validate({"shapes": [
        {"kind": "sphere", "centre": [0, 0, 0], "radius_m": 5},
        {"kind": "cylinder", "centre": [1, 2, 0], "radius_m": 300},
        {"kind": "box", "centre": [0, 0, 0], "size_m": [2, 4, 6], "yaw_deg": 90},
    ]})
    assert [type(s) for s in cfg.shapes] == [SphereObstacle, CylinderObstacle, BoxObstacle]
    assert cfg.detection_range_m == 260.0
    assert cfg.hand_rule is HandRule.LEFT
    box = cfg.shapes[2].shape()
    assert isinstance(box, Box)
    np.testing.assert_allclose(box.half_m, [1.0, 2.0, 3.0])
    assert box.yaw_rad == pytest.approx(math.pi / 2)
    cyl = obstacles_from_config(cfg.shapes).shapes[1]
    assert isinstance(cyl, Cylinder)
    assert math.isinf(cyl.z_min_m) and math.isinf(cyl.z_max_m)


@pytest.mark.parametrize(("data", "match"), [
    ({"shapes": [{"kind": "cylinder", "centre": [0, 0, 0], "radius_m": 1, "z_min_m": 5, "z_max_m": 5}]},
     "z_max_m: must be > z_min_m"),
    ({"standoff_m": 300.0}, "standoff_m: must not exceed detection_range_m"),
    ({"shapes": [{"kind": "sphere", "centre": [0, 0, 0], "radius_m": -1}]}, "radius_m"),
    ({"shapes": [{"kind": "cone", "centre": [0, 0, 0]}]}, "kind"),
])
def test_obstacles_config_rejects_invalid_tables(data, match):
    with pytest.raises(ValidationError, match=match):
        ObstaclesConfig.model_validate(data)


def test_check_obstacles_rejects_an_obstacle_near_the_source_naming_it():
    shapes_ = (CylinderObstacle(centre=(5000.0, 0.0, 0.0), radius_m=300.0),
               SphereObstacle(centre=(400.0, 0.0, 0.0), radius_m=100.0))
    with pytest.raises(ValueError, match=r"^obstacles\.shapes\.1: covers the source"):
        check_obstacles(shapes_, (0.0, 0.0, 0.0), 500.0)
    check_obstacles(shapes_, (0.0, 0.0, 0.0), 250.0)  # 300 m clear of the deployment area: fine


def test_check_obstacles_rejects_a_destination_inside_an_obstacle():
    shapes_ = (BoxObstacle(centre=(10_000.0, 0.0, 0.0), size_m=(100.0, 100.0, 100.0)),)
    with pytest.raises(ValueError, match=r"^obstacles\.shapes\.0: contains the destination"):
        check_obstacles(shapes_, (0.0, 0.0, 0.0), 500.0, destination=(10_000.0, 0.0, 0.0))
