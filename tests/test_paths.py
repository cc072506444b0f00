"""Tests for netswarm.geometry.paths: generated paths, polylines and arc-length resampling."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from netswarm.config import PathConfig, PathKind, parse_scenario
from netswarm.geometry.paths import arc_length, build_path, progress_m, resample

GENERATED = [PathKind.LINE, PathKind.SINE, PathKind.CIRCLE]


@pytest.mark.parametrize("kind", GENERATED)
def test_generated_path_length_is_within_half_percent_of_10_km(kind: PathKind):
    path = build_path(PathConfig(kind=kind))
    assert path.length_m == pytest.approx(10_000.0, rel=0.005)
    assert arc_length(path.waypoints) == pytest.approx(10_000.0, rel=0.005)


@pytest.mark.parametrize("kind", GENERATED)
def test_generated_path_first_waypoint_is_source(kind: PathKind):
    source = (120.0, -40.0, 0.0)
    path = build_path(PathConfig(kind=kind, source=source))
    np.testing.assert_allclose(path.waypoints[0], source, atol=1e-9)
    np.testing.assert_allclose(path.source, source, atol=1e-9)


@pytest.mark.parametrize("kind", GENERATED)
def test_generated_waypoint_spacing_does_not_exceed_configured_spacing(kind: PathKind):
    spacing = 150.0
    path = build_path(PathConfig(kind=kind, waypoint_spacing_m=spacing))
    gaps = np.linalg.norm(np.diff(path.waypoints, axis=0), axis=1)
    assert gaps.max() <= spacing + 1e-9
    assert gaps.min() > 0.0


def test_line_ends_length_m_along_direction():
    path = build_path(PathConfig(kind=PathKind.LINE, length_m=5000.0, direction=(0.0, 2.0, 0.0)))
    np.testing.assert_allclose(path.destination, (0.0, 5000.0, 0.0), atol=1e-9)


def test_full_circle_ends_where_it_starts():
    path = build_path(PathConfig(kind=PathKind.CIRCLE, arc_deg=360.0, source=(10.0, 20.0, 0.0)))
    np.testing.assert_allclose(path.destination, path.source, atol=1e-6)
    # ... and really goes round: its diameter is L / pi away at the far side.
    far = np.linalg.norm(path.waypoints - path.source, axis=1).max()
    assert far == pytest.approx(10_000.0 / np.pi, rel=1e-3)
    assert path.length_m == pytest.approx(10_000.0, rel=1e-6)


def test_default_circle_is_the_half_circle_to_the_opposite_point():
    path = build_path(PathConfig(kind=PathKind.CIRCLE, source=(10.0, 20.0, 0.0)))
    diameter = 2.0 * 10_000.0 / np.pi
    assert np.linalg.norm(path.destination - path.source) == pytest.approx(diameter, rel=1e-6)
    assert path.length_m == pytest.approx(10_000.0, rel=1e-6)
    # Every waypoint lies on the circle of radius L / pi.
    centre = (path.source + path.destination) / 2.0
    np.testing.assert_allclose(np.linalg.norm(path.waypoints - centre, axis=1), diameter / 2.0, rtol=1e-6)


@pytest.mark.parametrize("arc_deg", [0.0, -90.0, 361.0])
def test_circle_arc_outside_0_to_360_degrees_is_rejected(arc_deg):
    with pytest.raises(ValueError, match="arc_deg"):
        PathConfig(kind=PathKind.CIRCLE, arc_deg=arc_deg)


def test_circle_leaves_source_along_direction():
    path = build_path(PathConfig(kind=PathKind.CIRCLE))
    first_step = path.waypoints[1] - path.waypoints[0]
    assert first_step[0] > 0.9 * np.linalg.norm(first_step)


def test_sine_stays_within_amplitude_laterally():
    amplitude = 1500.0
    path = build_path(PathConfig(kind=PathKind.SINE, amplitude_m=amplitude))
    lateral = path.waypoints[:, 1]  # direction +x: the lateral axis is +y
    assert np.abs(lateral).max() <= amplitude + 1e-6
    assert np.abs(lateral).max() > 0.95 * amplitude
    np.testing.assert_allclose(path.waypoints[:, 2], 0.0, atol=1e-12)


def test_sine_ends_on_its_axis():
    path = build_path(PathConfig(kind=PathKind.SINE))
    assert abs(path.destination[1]) < 1e-6
    assert path.destination[0] > 0.0


def test_sine_with_zero_amplitude_is_a_straight_line():
    path = build_path(PathConfig(kind=PathKind.SINE, amplitude_m=0.0))
    np.testing.assert_allclose(path.waypoints[:, 1:], 0.0, atol=1e-12)
    assert path.length_m == pytest.approx(10_000.0)


def test_polyline_keeps_waypoints_as_given():
    wps = ((0.0, 0.0, 0.0), (2000.0, 0.0, 500.0), (3000.0, 1500.0, 500.0), (5000.0, 1500.0, 0.0))
    path = build_path(PathConfig(kind=PathKind.POLYLINE, waypoints=wps))
    np.testing.assert_array_equal(path.waypoints, np.array(wps))
    expected = sum(float(np.linalg.norm(np.subtract(b, a))) for a, b in itertools.pairwise(wps))
    assert path.length_m == pytest.approx(expected)
    assert path.n_waypoints == 4


@pytest.mark.parametrize("kind", GENERATED)
def test_3d_direction_gives_motion_in_all_three_axes(kind: PathKind):
    scenario = parse_scenario({"swarm": {"dimensions": 3},
                               "path": {"kind": kind.value, "direction": [1.0, 1.0, 1.0]}})
    path = build_path(scenario.path)
    extent = path.waypoints.max(axis=0) - path.waypoints.min(axis=0)
    assert (extent > 1000.0).all()


def test_3d_line_moves_equally_along_each_axis():
    path = build_path(PathConfig(kind=PathKind.LINE, direction=(1.0, 1.0, 1.0)))
    np.testing.assert_allclose(path.destination, np.full(3, 10_000.0 / np.sqrt(3.0)), rtol=1e-12)


def test_arc_length_of_hand_polyline():
    pts = np.array([[0.0, 0.0, 0.0], [3.0, 4.0, 0.0], [3.0, 4.0, 12.0]])
    assert arc_length(pts) == pytest.approx(17.0)


# ---------------------------------------------------------------------------------- resample
_coord = st.floats(min_value=-1000.0, max_value=1000.0, allow_nan=False, allow_infinity=False)
_point = st.tuples(_coord, _coord, _coord)


@st.composite
def polylines(draw) -> np.ndarray:
    pts = np.array(draw(st.lists(_point, min_size=2, max_size=8)), dtype=float)
    # consecutive points must differ noticeably (as PathConfig demands)
    gaps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    pts = pts[np.concatenate(([True], gaps > 1e-3))]
    if pts.shape[0] < 2:
        pts = np.vstack([pts[:1], pts[:1] + np.array([1.0, 0.0, 0.0])])
    return pts


_spacing = st.floats(min_value=0.5, max_value=5000.0, allow_nan=False, allow_infinity=False)


@settings(max_examples=150, deadline=None)
@given(pts=polylines(), spacing=_spacing)
def test_resample_keeps_both_endpoints(pts: np.ndarray, spacing: float):
    out = resample(pts, spacing)
    np.testing.assert_allclose(out[0], pts[0], atol=1e-9)
    np.testing.assert_allclose(out[-1], pts[-1], atol=1e-6)


@settings(max_examples=150, deadline=None)
@given(pts=polylines(), spacing=_spacing)
def test_resample_never_lengthens_and_points_lie_on_polyline_spaced_in_arc_length(pts, spacing):
    out = resample(pts, spacing)
    total = arc_length(pts)
    # chords cannot be longer than the arcs they cut
    assert arc_length(out) <= total * (1 + 1e-9) + 1e-9
    gaps = np.linalg.norm(np.diff(out, axis=0), axis=1)
    assert gaps.max() <= spacing * (1 + 1e-9) + 1e-9
    n = out.shape[0] - 1
    assert n == max(1, int(np.ceil(total / spacing - 1e-9)))


@settings(max_examples=150, deadline=None)
@given(
    origin=_point,
    direction=_point.filter(lambda v: np.linalg.norm(v) > 1e-3),
    steps=st.lists(st.floats(min_value=0.01, max_value=2000.0), min_size=1, max_size=8),
    spacing=_spacing,
)
def test_resample_preserves_total_length_of_straight_polylines(origin, direction, steps, spacing):
    u = np.asarray(direction) / np.linalg.norm(direction)
    s = np.concatenate(([0.0], np.cumsum(steps)))
    pts = np.asarray(origin) + s[:, None] * u
    out = resample(pts, spacing)
    assert arc_length(out) == pytest.approx(arc_length(pts), rel=1e-9, abs=1e-6)


@settings(max_examples=100, deadline=None)
@given(
    amplitude=st.floats(min_value=0.0, max_value=2000.0),
    spacing=st.floats(min_value=20.0, max_value=200.0),
)
def test_resample_of_dense_sine_preserves_length_within_half_percent(amplitude, spacing):
    path = build_path(PathConfig(kind=PathKind.SINE, amplitude_m=amplitude, waypoint_spacing_m=spacing))
    assert arc_length(path.waypoints) == pytest.approx(path.length_m, rel=0.005)


def test_progress_is_the_arc_length_of_the_nearest_point_on_the_path() -> None:
    path = build_path(PathConfig(kind="line", length_m=10_000.0))
    pts = np.array([[0.0, 0.0, 0.0], [5000.0, 300.0, 0.0], [10_000.0, 0.0, 0.0], [11_000.0, 0.0, 0.0]])
    np.testing.assert_allclose(progress_m(path, pts), [0.0, 5000.0, 10_000.0, 10_000.0], atol=1e-6)


def test_progress_on_a_closed_circle_follows_the_hint() -> None:
    path = build_path(PathConfig(kind="circle", arc_deg=360.0))
    at_s = np.repeat(path.source[None, :] + [1.0, 0.0, 0.0], 2, axis=0)
    got = progress_m(path, at_s, hint_m=np.array([100.0, 9_500.0]))
    assert got[0] < 5.0 and got[1] > path.length_m - 5.0


def test_progress_near_t_is_found_when_the_distance_travelled_far_exceeds_the_path() -> None:
    # Issue #13: 4 km travelled (round an obstacle) on a 2.6 km polyline; the hint ruled out every
    # segment and the robot 79 m from T was put at 1354 m, so no robot counted as arrived.
    path = build_path(PathConfig(kind=PathKind.POLYLINE, waypoints=((0.0, 0.0, 0.0), (-292.3, 1321.9, 0.0),
                                                                     (-1556.5, 1534.4, 0.0))))
    near_t = np.array([[-1515.1, 1602.0, 0.0]])
    got = progress_m(path, near_t, hint_m=np.array([4_000.0]))
    assert got[0] == pytest.approx(progress_m(path, near_t)[0])
    assert got[0] > path.length_m - 100.0


def test_progress_of_many_points_is_worked_out_in_chunks_with_the_same_answers() -> None:
    # Thousands of robots on a long path are projected a chunk at a time (bounded memory); each point's
    # answer must be the one it gets alone.
    from netswarm.geometry import paths

    path = build_path(PathConfig(kind="sine", length_m=50_000.0))
    rng = np.random.default_rng(4)
    pts = np.column_stack([rng.uniform(0, 50_000, 3000), rng.uniform(-800, 800, 3000), np.zeros(3000)])
    hint = rng.uniform(0, 50_000, 3000)
    assert pts.shape[0] * (path.n_waypoints - 1) > paths._PROGRESS_CHUNK
    chunked = progress_m(path, pts, hint_m=hint)
    one_by_one = np.array([progress_m(path, pts[i:i + 1], hint_m=hint[i:i + 1])[0]
                           for i in range(0, 3000, 97)])
    assert np.array_equal(chunked[::97], one_by_one)
