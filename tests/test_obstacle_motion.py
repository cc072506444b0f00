"""Tests for netswarm.control.obstacle_motion: how a walker's force is composed while it walks a boundary
(issue #13: its topology force may slow the walk, never hold it; in 3-D it keeps the walker in its plane)."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from netswarm.config import parse_scenario
from netswarm.control.avoidance import FREE, BoundaryParams, boundary_step
from netswarm.control.motion import ControlOutput, LeaderlessController
from netswarm.control.obstacle_motion import ObstacleMotion
from netswarm.geometry.obstacles import obstacles_from_config
from netswarm.geometry.paths import build_path

CAP = 100.0  # motion.guidance_cap_m: the walker's |F_G|


def _setup(dimensions: int = 2, kind: str = "cylinder", **obstacles: Any):
    sc = parse_scenario({
        "name": "walker", "swarm": {"n_robots": 2, "dimensions": dimensions},
        "path": {"kind": "line", "length_m": 4000.0},
        "obstacles": {"shapes": [{"kind": kind, "centre": [2000.0, 0.0, 0.0], "radius_m": 300.0}],
                      **obstacles},
    })
    path = build_path(sc.path)
    obstacles_ = obstacles_from_config(sc.obstacles.shapes)
    motion = ObstacleMotion(sc, path, obstacles_)
    controller = LeaderlessController(sc, path)
    # Robot 0 is at D = 260 m before the obstacle, head-on, heading for (1600, 0, 0) (waypoints every
    # 200 m), which lies within D of it: it starts its walk this round.
    believed = np.array([[1440.0, 0.0, 0.0], [1000.0, 0.0, 0.0]])
    controller.next_waypoint[:] = 8
    params = BoundaryParams.from_config(sc.obstacles, dimensions)
    heading = boundary_step(FREE, believed[0], path.waypoints, 8, obstacles_, params).direction
    assert heading is not None
    return motion, controller, believed, heading


def _adjust(motion, controller, believed, f_topology):
    zero = np.zeros((2, 3))
    out = ControlOutput(zero.copy(), zero.copy(), np.asarray(f_topology, dtype=float), zero.copy(),
                        np.zeros(0, dtype=np.int64))
    adjusted, _ = motion.adjust(out, believed, controller, np.array([0]), np.ones(2, dtype=bool))
    return adjusted.velocity[0]


def test_followers_pushing_exactly_against_the_walk_do_not_hold_the_walker():
    motion, controller, believed, heading = _setup()
    # beta_G = beta_T = 1/2: a topology force of -|F_G| along the walk cancels it exactly (the box stall).
    v = _adjust(motion, controller, believed, [-CAP * heading, np.zeros(3)])
    assert float(v @ heading) > 5.0  # it walks on (m/s)


def test_full_walker_topology_keeps_the_earlier_wiring_in_which_the_walker_is_held():
    motion, controller, believed, heading = _setup(walker_topology="full")
    v = _adjust(motion, controller, believed, [-CAP * heading, np.zeros(3)])
    assert float(np.linalg.norm(v)) < 1e-9


def test_a_walker_only_slowed_by_its_followers_moves_exactly_as_before():
    f_t = None
    speeds = []
    for rule in ("bounded", "full"):
        motion, controller, believed, heading = _setup(walker_topology=rule)
        f_t = [-0.5 * CAP * heading + np.array([0.0, 30.0, 0.0]), np.zeros(3)]
        speeds.append(_adjust(motion, controller, believed, f_t))
    np.testing.assert_array_equal(speeds[0], speeds[1])
    assert float(np.linalg.norm(speeds[0])) > 0.0


@pytest.mark.parametrize(("rule", "leaves_plane"), [("bounded", False), ("full", True)])
def test_in_3d_the_walkers_topology_force_does_not_push_it_out_of_its_plane(rule, leaves_plane):
    motion, controller, believed, heading = _setup(3, "sphere", walker_topology=rule)
    assert abs(heading[2]) < 1e-12  # head-on at a sphere: the horizontal following plane
    v = _adjust(motion, controller, believed, [np.array([0.0, 0.0, 80.0]), np.zeros(3)])
    assert bool(abs(v[2]) > 1.0) is leaves_plane
    assert float(v @ heading) > 5.0
