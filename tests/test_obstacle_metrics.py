"""ObstacleMetricsAccumulator fed by hand: bypass windows, E_oa (eqs. 10-11), what counts as a bypass, and
S_ta over the bypass windows."""

from __future__ import annotations

import math

import numpy as np
import pytest

from netswarm.geometry.obstacles import Box, Cylinder, Obstacles, Shape, Sphere
from netswarm.metrics import MetricsAccumulator
from netswarm.metrics.obstacles import ObstacleMetricsAccumulator

R, D = 100.0, 50.0  # offset circle radius R + D = 150 m, centred on the origin
ALONG = np.array([1.0, 0.0, 0.0])
BEFORE_V, PAST_V = -400.0, 400.0  # x of every robot in a round (V lies at x = 150, the path runs along +x)


def _on_circle(deg: float) -> np.ndarray:
    a = math.radians(deg)
    return np.array([(R + D) * math.cos(a), (R + D) * math.sin(a), 0.0])


class Feed:
    """An obstacle accumulator and the run's MetricsAccumulator, fed round by round as the run does."""

    def __init__(self, n: int = 2, shape: Shape | None = None) -> None:
        self.n = n
        obstacles = Obstacles((shape if shape is not None else Cylinder(np.zeros(3), R),))
        self.acc = ObstacleMetricsAccumulator(obstacles, D, counterclockwise=True, n_robots=n)
        self.stab = MetricsAccumulator(n, 300.0, 260.0, 0.5)

    def round(self, x: float, odometer: list[float], keys: list[int] | None = None) -> None:
        n = self.n
        none = np.zeros(0, dtype=np.int64)
        k = np.array(sorted(keys or []), dtype=np.int64)
        self.stab.observe(alive=np.ones(n, dtype=bool), src=none, dst=none, dist=np.zeros(0),
                          near_dist=np.zeros(0), table_keys=k, table_age_s=np.zeros(k.shape[0]),
                          table_true_dist=np.zeros(k.shape[0]))
        pos = np.tile([x, 0.0, 0.0], (n, 1))
        self.acc.observe(pos, np.ones(n, dtype=bool), np.array(odometer), np.zeros(n, dtype=bool),
                         self.stab)


def test_bypass_starts_at_the_hit_point_of_the_robot_that_resumes_not_of_one_that_yielded() -> None:
    f = Feed()
    zero = np.zeros(2)
    f.acc.on_hit(0, 0, _on_circle(135.0), zero)   # robot 0 hits first, then yields to robot 1
    f.acc.on_hit(1, 0, _on_circle(225.0), zero)   # the winner's U
    f.round(BEFORE_V, [0.0, 0.0])
    f.acc.on_resume(1, _on_circle(0.0), ALONG, zero)  # V: 135 deg counterclockwise from the winner's U
    f.round(PAST_V, [400.0, 400.0])
    out = f.acc.finish()
    assert out["bypasses"] == 1
    theta = math.radians(135.0)  # from robot 0's U it would be 225 deg
    assert out["obstacle_efficiency_swarm"] == pytest.approx(theta * (R + D) / 400.0)


def test_resume_of_a_robot_that_never_hit_opens_no_bypass() -> None:
    f = Feed()
    f.acc.on_hit(0, 0, _on_circle(180.0), np.zeros(2))
    f.round(BEFORE_V, [0.0, 0.0])
    f.acc.on_resume(1, _on_circle(0.0), ALONG, np.zeros(2))
    f.round(PAST_V, [400.0, 400.0])
    assert f.acc.finish()["bypasses"] == 0


def test_walker_efficiency_divides_the_arc_by_the_walkers_own_u_to_v_distance() -> None:
    f = Feed(3)
    f.acc.on_hit(2, 0, _on_circle(180.0), np.array([10.0, 20.0, 30.0]))
    f.round(BEFORE_V, [10.0, 20.0, 30.0])
    f.acc.on_resume(2, _on_circle(0.0), ALONG, np.array([400.0, 420.0, 530.0]))  # the walker: 500 m U -> V
    f.round(PAST_V, [810.0, 820.0, 830.0])  # the window: 800 m each
    out = f.acc.finish()
    arc = math.pi * (R + D)
    assert out["obstacle_efficiency_walker"] == pytest.approx(arc / 500.0)
    assert out["obstacle_efficiency_swarm"] == pytest.approx(arc / 800.0)


def test_obstacle_efficiency_is_the_walker_definition() -> None:
    f = Feed()
    f.acc.on_hit(0, 0, _on_circle(180.0), np.zeros(2))
    f.round(BEFORE_V, [0.0, 0.0])
    f.acc.on_resume(0, _on_circle(0.0), ALONG, np.array([600.0, 500.0]))
    f.round(PAST_V, [900.0, 900.0])
    out = f.acc.finish()
    assert out["obstacle_efficiency"] == out["obstacle_efficiency_walker"] == pytest.approx(
        math.pi * (R + D) / 600.0)


@pytest.mark.parametrize("shape", [Sphere(np.zeros(3), R), Box(np.zeros(3), np.full(3, R))],
                         ids=["sphere", "box"])
def test_bypass_of_any_shape_is_counted_but_e_oa_stays_undefined(shape: Shape) -> None:
    f = Feed(shape=shape)
    f.acc.on_hit(0, 0, _on_circle(180.0), np.zeros(2))
    f.round(BEFORE_V, [0.0, 0.0])
    f.acc.on_resume(0, _on_circle(0.0), ALONG, np.array([500.0, 500.0]))
    f.round(PAST_V, [800.0, 800.0])
    out = f.acc.finish()
    assert out["bypasses"] == 1
    assert math.isnan(out["obstacle_efficiency"]) and math.isnan(out["obstacle_efficiency_swarm"])


def test_bypass_stability_is_eq_9_over_the_rounds_of_the_bypass_window_only() -> None:
    # Two robots; table key owner * 2 + neighbour: 1 = robot 0 hears 1, 2 = robot 1 hears 0.
    f = Feed()
    f.round(BEFORE_V, [0.0, 0.0], keys=[])
    f.round(BEFORE_V, [0.0, 0.0], keys=[])
    f.acc.on_hit(1, 0, _on_circle(180.0), np.zeros(2))
    f.round(BEFORE_V, [0.0, 0.0], keys=[1])      # the hit round (robot 0 changes): the window starts after it
    f.round(BEFORE_V, [0.0, 0.0], keys=[1, 2])   # robot 1's set changes: inside
    f.acc.on_resume(1, _on_circle(0.0), ALONG, np.full(2, 100.0))
    f.round(BEFORE_V, [100.0, 100.0], keys=[1, 2])
    f.round(PAST_V, [200.0, 200.0], keys=[1, 2])  # everyone past V: the window's last round
    f.round(PAST_V, [300.0, 300.0], keys=[2])     # robot 0's set changes: after the window
    out = f.acc.finish()
    # Window: 3 rounds; robot 0 changed in none, robot 1 in one.
    assert out["topology_stability_bypass"] == pytest.approx(np.mean([1.0, 1.0 - 1.0 / 3.0]))
    assert f.stab.stability() == pytest.approx(np.mean([1.0 - 2.0 / 6.0, 1.0 - 1.0 / 6.0]))


def test_bypass_stability_is_nan_without_a_completed_bypass() -> None:
    f = Feed()
    f.acc.on_hit(0, 0, _on_circle(180.0), np.zeros(2))  # a claimant that yields: no resume, no bypass
    for keys in ([], [1], [1, 2]):
        f.round(BEFORE_V, [0.0, 0.0], keys=keys)
    assert math.isnan(f.acc.finish()["topology_stability_bypass"])
