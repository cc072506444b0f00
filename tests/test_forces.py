"""Tests for netswarm.control.forces: eqs. (1)-(6) against hand-computed values and properties."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from netswarm.config import AttractionLaw
from netswarm.control.forces import (
    guidance_force,
    lane_guidance_force,
    pair_forces,
    resultant_force,
    speed_from_force,
    sum_by_owner,
    topology_force,
    velocity_from_force,
)

RD = 260.0
RC = 300.0
M = 2.0e7
VMAX = 20.0


def _pair(own, other, law=AttractionLaw.SPRING, spring_gain=None):
    return pair_forces(np.atleast_2d(np.asarray(own, dtype=float)),
                       np.atleast_2d(np.asarray(other, dtype=float)),
                       desired_m=RD, range_m=RC, repulsion_m3=M, law=law, spring_gain=spring_gain)


# ------------------------------------------------------------------------------------ eq. (1)
def test_guidance_is_vector_from_position_to_target():
    f = guidance_force(np.array([[10.0, 20.0, 0.0]]), np.array([[40.0, 60.0, 0.0]]))
    np.testing.assert_allclose(f, [[30.0, 40.0, 0.0]])


def test_guidance_cap_shortens_to_cap_keeping_direction():
    f = guidance_force(np.array([[0.0, 0.0, 0.0]]), np.array([[30.0, 40.0, 0.0]]), cap_m=10.0)
    np.testing.assert_allclose(f, [[6.0, 8.0, 0.0]])


def test_guidance_cap_leaves_short_vector_unchanged():
    f = guidance_force(np.array([[0.0, 0.0, 0.0]]), np.array([[30.0, 40.0, 0.0]]), cap_m=100.0)
    np.testing.assert_allclose(f, [[30.0, 40.0, 0.0]])


def test_guidance_at_target_is_zero_with_cap():
    f = guidance_force(np.array([[5.0, 5.0, 5.0]]), np.array([[5.0, 5.0, 5.0]]), cap_m=10.0)
    np.testing.assert_array_equal(f, np.zeros((1, 3)))


# --------------------------------------------------------------------------------- eqs. (2)-(3)
def test_paper_attraction_magnitude_equals_distance_toward_neighbour():
    f_a, f_r = _pair([0.0, 0.0, 0.0], [280.0, 0.0, 0.0], law=AttractionLaw.PAPER)
    np.testing.assert_allclose(f_a, [[280.0, 0.0, 0.0]])
    np.testing.assert_array_equal(f_r, np.zeros((1, 3)))


def test_paper_attraction_applies_beyond_range_for_table_entries():
    f_a, _ = _pair([0.0, 0.0, 0.0], [0.0, 0.0, 350.0], law=AttractionLaw.PAPER)
    np.testing.assert_allclose(f_a, [[0.0, 0.0, 350.0]])


def test_spring_attraction_magnitude_is_rd_times_excess_over_band():
    f_a, f_r = _pair([0.0, 0.0, 0.0], [0.0, 280.0, 0.0], law=AttractionLaw.SPRING)
    expected = RD * (280.0 - RD) / (RC - RD)  # 130
    np.testing.assert_allclose(f_a, [[0.0, expected, 0.0]])
    assert expected == pytest.approx(130.0)
    np.testing.assert_array_equal(f_r, np.zeros((1, 3)))


def test_spring_attraction_equals_rd_at_range_limit():
    f_a, _ = _pair([0.0, 0.0, 0.0], [RC, 0.0, 0.0], law=AttractionLaw.SPRING)
    np.testing.assert_allclose(f_a, [[RD, 0.0, 0.0]])


def test_spring_attraction_uses_explicit_gain():
    f_a, _ = _pair([0.0, 0.0, 0.0], [270.0, 0.0, 0.0], law=AttractionLaw.SPRING, spring_gain=2.0)
    np.testing.assert_allclose(f_a, [[20.0, 0.0, 0.0]])


def test_attraction_direction_is_toward_neighbour_diagonal():
    own = np.array([100.0, 100.0, 0.0])
    other = own + np.array([180.0, 240.0, 0.0])  # D = 300
    f_a, _ = _pair(own, other, law=AttractionLaw.PAPER)
    np.testing.assert_allclose(f_a, [[180.0, 240.0, 0.0]])


def test_repulsion_points_away_from_neighbour():
    f_a, f_r = _pair([0.0, 0.0, 0.0], [0.0, 200.0, 0.0])
    expected = M / 200.0**2 - M / RD**2
    np.testing.assert_allclose(f_r, [[0.0, -expected, 0.0]])
    np.testing.assert_array_equal(f_a, np.zeros((1, 3)))
    assert expected == pytest.approx(500.0 - 2.0e7 / 67600.0)


def test_repulsion_vanishes_at_desired_distance():
    f_a, f_r = _pair([0.0, 0.0, 0.0], [RD, 0.0, 0.0])
    np.testing.assert_allclose(f_r, np.zeros((1, 3)), atol=1e-12)
    np.testing.assert_array_equal(f_a, np.zeros((1, 3)))


@pytest.mark.parametrize("law", list(AttractionLaw))
def test_coincident_robots_exert_no_force(law: AttractionLaw):
    f_a, f_r = _pair([5.0, 5.0, 5.0], [5.0, 5.0, 5.0], law=law)
    np.testing.assert_array_equal(f_a, np.zeros((1, 3)))
    np.testing.assert_array_equal(f_r, np.zeros((1, 3)))


@pytest.mark.parametrize("law", list(AttractionLaw))
@pytest.mark.parametrize("d", [1.0, 50.0, 200.0, 259.0, 261.0, 280.0, 300.0, 400.0])
def test_exactly_one_of_attraction_and_repulsion_is_nonzero(law: AttractionLaw, d: float):
    f_a, f_r = _pair([0.0, 0.0, 0.0], [d, 0.0, 0.0], law=law)
    a_nonzero = bool(np.linalg.norm(f_a) > 0.0)
    r_nonzero = bool(np.linalg.norm(f_r) > 0.0)
    assert a_nonzero != r_nonzero
    assert a_nonzero == (d > RD)


def test_pair_forces_are_vectorised_per_edge():
    own = np.zeros((3, 3))
    other = np.array([[280.0, 0.0, 0.0], [0.0, 100.0, 0.0], [0.0, 0.0, 0.0]])
    f_a, f_r = pair_forces(own, other, desired_m=RD, range_m=RC, repulsion_m3=M, law=AttractionLaw.PAPER)
    assert f_a.shape == f_r.shape == (3, 3)
    np.testing.assert_allclose(f_a[0], [280.0, 0.0, 0.0])
    np.testing.assert_allclose(f_r[1], [0.0, -(M / 100.0**2 - M / RD**2), 0.0])
    np.testing.assert_array_equal(f_a[2], 0.0)
    np.testing.assert_array_equal(f_r[2], 0.0)


# ----------------------------------------------------------------------------------- sum, eq. (4)-(5)
def test_sum_by_owner_adds_edges_per_robot_and_zero_for_lonely():
    owner = np.array([0, 0, 2])
    vec = np.array([[1.0, 2.0, 3.0], [10.0, 20.0, 30.0], [-1.0, 0.0, 1.0]])
    out = sum_by_owner(owner, vec, 4)
    np.testing.assert_allclose(out, [[11.0, 22.0, 33.0], [0.0, 0.0, 0.0], [-1.0, 0.0, 1.0], [0.0, 0.0, 0.0]])


def test_topology_force_weights_attraction_and_repulsion():
    sum_a = np.array([[10.0, 0.0, 0.0], [0.0, 4.0, 0.0]])
    sum_r = np.array([[0.0, -6.0, 0.0], [0.0, 0.0, 8.0]])
    f_t = topology_force(sum_a, sum_r, np.array([0.25, 0.5]), np.array([0.75, 0.5]))
    np.testing.assert_allclose(f_t, [[2.5, -4.5, 0.0], [0.0, 2.0, 4.0]])


def test_resultant_force_weights_guidance_and_topology():
    f_g = np.array([[100.0, 0.0, 0.0]])
    f_t = np.array([[0.0, 40.0, 0.0]])
    f_rs = resultant_force(f_g, f_t, np.array([0.6]), np.array([0.4]))
    np.testing.assert_allclose(f_rs, [[60.0, 16.0, 0.0]])


# ----------------------------------------------------------------------------------------- eq. (6)
def test_speed_matches_eq6_by_hand():
    f = np.array([[30.0, 40.0, 0.0]])  # |F| = 50
    v = speed_from_force(f, VMAX, force_scale_m=40.0)
    np.testing.assert_allclose(v, [math.atan(50.0 / 40.0) * 2.0 / math.pi * VMAX])


def test_speed_with_unit_scale_is_paper_formula():
    v = speed_from_force(np.array([[1.0, 0.0, 0.0]]), VMAX)
    np.testing.assert_allclose(v, [VMAX / 2.0])  # arctan(1) = pi/4


def test_speed_is_zero_for_zero_force():
    np.testing.assert_array_equal(speed_from_force(np.zeros((1, 3)), VMAX, 40.0), [0.0])


def test_speed_stays_below_vmax_for_large_forces():
    mags = np.array([1.0, 1e2, 1e4, 1e6])
    v = speed_from_force(np.column_stack([mags, np.zeros(4), np.zeros(4)]), VMAX, 40.0)
    assert (v < VMAX).all()
    assert v[-1] > 0.999 * VMAX


def test_speed_is_strictly_increasing_in_force_magnitude():
    mags = np.linspace(0.0, 5000.0, 200)
    v = speed_from_force(np.column_stack([mags, np.zeros_like(mags), np.zeros_like(mags)]), VMAX, 40.0)
    assert (np.diff(v) > 0.0).all()


@given(a=st.floats(0.0, 1e6), b=st.floats(0.0, 1e6))
def test_speed_is_monotone_in_force_magnitude(a: float, b: float):
    lo, hi = sorted((a, b))
    v = speed_from_force(np.array([[lo, 0.0, 0.0], [0.0, hi, 0.0]]), VMAX, 40.0)
    assert v[0] <= v[1]


def test_velocity_has_direction_of_force_and_eq6_speed():
    f = np.array([[30.0, -40.0, 120.0]])
    vel = velocity_from_force(f, VMAX, 40.0)
    unit_f = f / np.linalg.norm(f)
    np.testing.assert_allclose(vel / np.linalg.norm(vel), unit_f, rtol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(vel, axis=1), speed_from_force(f, VMAX, 40.0))


def test_velocity_of_zero_force_is_zero_not_nan():
    vel = velocity_from_force(np.zeros((2, 3)), VMAX, 40.0)
    np.testing.assert_array_equal(vel, np.zeros((2, 3)))


_coord = st.floats(min_value=-2000.0, max_value=2000.0, allow_nan=False, allow_infinity=False)
_vec = st.tuples(_coord, _coord, _coord)


@settings(max_examples=200)
@given(f=_vec)
def test_velocity_direction_equals_force_direction(f):
    force = np.array([f])
    mag = np.linalg.norm(force)
    assume(mag > 1e-6)
    vel = velocity_from_force(force, VMAX, 40.0)
    speed = np.linalg.norm(vel)
    assert speed > 0.0
    np.testing.assert_allclose(vel[0] / speed, force[0] / mag, atol=1e-9)


# --------------------------------------------------------------------------------------- properties
@settings(max_examples=200)
@given(a=_vec, b=_vec, law=st.sampled_from(list(AttractionLaw)))
def test_pair_forces_are_antisymmetric(a, b, law):
    d = math.dist(a, b)
    assume(d == 0.0 or d > 1e-6)
    fa_ij, fr_ij = _pair(a, b, law=law)
    fa_ji, fr_ji = _pair(b, a, law=law)
    np.testing.assert_allclose(fa_ij, -fa_ji, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(fr_ij, -fr_ji, rtol=1e-12, atol=1e-12)


@settings(max_examples=200)
@given(a=_vec, b=_vec, law=st.sampled_from(list(AttractionLaw)))
def test_exactly_one_pair_force_acts_away_from_desired_distance(a, b, law):
    d = math.dist(a, b)
    assume(d > 1e-3 and abs(d - RD) > 1e-6)
    f_a, f_r = _pair(a, b, law=law)
    assert (np.linalg.norm(f_a) > 0.0) != (np.linalg.norm(f_r) > 0.0)


@settings(max_examples=200)
@given(a=_vec, b=_vec, law=st.sampled_from(list(AttractionLaw)))
def test_velocity_from_pair_forces_never_exceeds_vmax(a, b, law):
    # physically meaningful separations only: below ~1e-73 m the repulsion overflows (see report)
    d = math.dist(a, b)
    assume(d == 0.0 or d > 1e-6)
    f_a, f_r = _pair(a, b, law=law)
    for force in (f_a, f_r, f_a + f_r):
        vel = velocity_from_force(force, VMAX, 1.0)
        assert np.linalg.norm(vel) <= VMAX
        assert np.isfinite(vel).all()


@settings(max_examples=200)
@given(f=_vec, scale=st.floats(0.1, 1000.0))
def test_speed_never_exceeds_vmax(f, scale):
    v = speed_from_force(np.array([f]), VMAX, scale)
    assert 0.0 <= v[0] <= VMAX


# -------------------------------------------------------------------------------- lane guidance
@settings(max_examples=200)
@given(pos=_vec, start=_vec, target=_vec, cap=st.one_of(st.none(), st.floats(1.0, 500.0)))
def test_lane_guidance_with_full_lateral_gain_equals_guidance(pos, start, target, cap):
    assume(math.dist(start, target) > 1e-3)
    p, s, t = (np.array([v]) for v in (pos, start, target))
    np.testing.assert_allclose(lane_guidance_force(p, s, t, 1.0, cap), guidance_force(p, t, cap),
                               rtol=1e-9, atol=1e-6)


@settings(max_examples=200)
@given(pos=_vec, start=_vec, target=_vec)
def test_lane_guidance_with_zero_lateral_gain_is_parallel_to_segment(pos, start, target):
    assume(math.dist(start, target) > 1.0)
    p, s, t = (np.array([v]) for v in (pos, start, target))
    f = lane_guidance_force(p, s, t, 0.0)[0]
    seg = (t - s)[0]
    u = seg / np.linalg.norm(seg)
    cross_track = f - np.dot(f, u) * u
    assert np.linalg.norm(cross_track) <= 1e-9 * max(1.0, np.linalg.norm(f))
    # and its along-track part is the along-track part of P_{i+1} - C
    assert np.dot(f, u) == pytest.approx(np.dot((t - p)[0], u), rel=1e-9, abs=1e-6)


def test_lane_guidance_hand_value_scales_cross_track():
    pos = np.array([[50.0, 40.0, 0.0]])
    start = np.array([[0.0, 0.0, 0.0]])
    target = np.array([[100.0, 0.0, 0.0]])
    f = lane_guidance_force(pos, start, target, 0.25)
    np.testing.assert_allclose(f, [[50.0, -10.0, 0.0]])
