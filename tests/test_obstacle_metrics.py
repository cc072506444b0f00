"""ObstacleMetricsAccumulator fed by hand: bypass windows, E_oa (eqs. 10-11) and what counts as a bypass."""

from __future__ import annotations

import math

import numpy as np
import pytest

from netswarm.geometry.obstacles import Box, Cylinder, Obstacles, Sphere
from netswarm.obstacle_metrics import ObstacleMetricsAccumulator

R, D = 100.0, 50.0  # offset circle radius R + D = 150 m, centred on the origin
ALONG = np.array([1.0, 0.0, 0.0])


def _on_circle(deg: float) -> np.ndarray:
    a = math.radians(deg)
    return np.array([(R + D) * math.cos(a), (R + D) * math.sin(a), 0.0])


def _acc(n: int = 2) -> ObstacleMetricsAccumulator:
    cyl = Cylinder(np.zeros(3), R)
    return ObstacleMetricsAccumulator(Obstacles((cyl,)), D, counterclockwise=True, n_robots=n)


def _everyone_past_v(acc: ObstacleMetricsAccumulator, odometer: list[float]) -> None:
    n = acc.n_robots
    pos = np.tile([400.0, 0.0, 0.0], (n, 1))
    acc.observe(pos, np.ones(n, dtype=bool), np.array(odometer), np.zeros(n, dtype=bool))


def test_bypass_starts_at_the_hit_point_of_the_robot_that_resumes_not_of_one_that_yielded() -> None:
    acc = _acc()
    zero = np.zeros(2)
    acc.on_hit(0, 0, _on_circle(135.0), zero)   # robot 0 hits first, then yields to robot 1
    acc.on_hit(1, 0, _on_circle(225.0), zero)   # the winner's U
    acc.on_resume(1, _on_circle(0.0), ALONG, zero)  # V: 135 deg counterclockwise from the winner's U
    _everyone_past_v(acc, [400.0, 400.0])
    out = acc.finish()
    assert out["bypasses"] == 1
    theta = math.radians(135.0)  # from robot 0's U it would be 225 deg
    assert out["obstacle_efficiency_swarm"] == pytest.approx(theta * (R + D) / 400.0)


def test_resume_of_a_robot_that_never_hit_opens_no_bypass() -> None:
    acc = _acc()
    acc.on_hit(0, 0, _on_circle(180.0), np.zeros(2))
    acc.on_resume(1, _on_circle(0.0), ALONG, np.zeros(2))
    _everyone_past_v(acc, [400.0, 400.0])
    assert acc.finish()["bypasses"] == 0


def test_walker_efficiency_divides_the_arc_by_the_walkers_own_u_to_v_distance() -> None:
    acc = _acc(3)
    acc.on_hit(2, 0, _on_circle(180.0), np.array([10.0, 20.0, 30.0]))
    acc.on_resume(2, _on_circle(0.0), ALONG, np.array([400.0, 420.0, 530.0]))  # the walker: 500 m U -> V
    _everyone_past_v(acc, [810.0, 820.0, 830.0])  # the window: 800 m each
    out = acc.finish()
    arc = math.pi * (R + D)
    assert out["obstacle_efficiency_walker"] == pytest.approx(arc / 500.0)
    assert out["obstacle_efficiency_swarm"] == pytest.approx(arc / 800.0)


def test_obstacle_efficiency_is_the_walker_definition() -> None:
    acc = _acc(2)
    acc.on_hit(0, 0, _on_circle(180.0), np.zeros(2))
    acc.on_resume(0, _on_circle(0.0), ALONG, np.array([600.0, 500.0]))
    _everyone_past_v(acc, [900.0, 900.0])
    out = acc.finish()
    assert out["obstacle_efficiency"] == out["obstacle_efficiency_walker"] == pytest.approx(
        math.pi * (R + D) / 600.0)


@pytest.mark.parametrize("shape", [Sphere(np.zeros(3), R), Box(np.zeros(3), np.full(3, R))],
                         ids=["sphere", "box"])
def test_bypass_of_any_shape_is_counted_but_e_oa_stays_undefined(shape: Sphere | Box) -> None:
    acc = ObstacleMetricsAccumulator(Obstacles((shape,)), D, counterclockwise=True, n_robots=2)
    acc.on_hit(0, 0, _on_circle(180.0), np.zeros(2))
    acc.on_resume(0, _on_circle(0.0), ALONG, np.array([500.0, 500.0]))
    _everyone_past_v(acc, [800.0, 800.0])
    out = acc.finish()
    assert out["bypasses"] == 1
    assert math.isnan(out["obstacle_efficiency"]) and math.isnan(out["obstacle_efficiency_swarm"])
