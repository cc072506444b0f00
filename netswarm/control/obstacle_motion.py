"""Table IV in the control loop: who walks the boundary, who is held off the wall, who has an encounter.

This layer runs after the Table II/III controller of a round and changes its output for robots near an
obstacle, from each robot's believed position (its sensed obstacle placed in its own GPS frame):

* **walkers** — the leader, or a temporary leader (Algorithm 4.1): while it follows a boundary
  (:func:`control.avoidance.boundary_step`), its guidance force F_G points along the walk with the
  magnitude cap of eq. (1) (``motion.guidance_cap_m``) and eq. (5) recombines it with its topology force
  — which may slow the walk, but (``walker_topology = "bounded"``) never hold it still; the walk owns its
  waypoint index;
* **everyone** within D (Algorithm 4.2's support force, Fig. 3(a)): the component of F_RS pushing into
  the obstacle is cancelled, then eq. (6) gives the velocity;
* **encounters** (the trigger of Algorithm 4.3): a robot has one when an obstacle within D blocks the
  way to its next waypoint (the walker's own test) — unless it has already been led round that
  obstacle, or left an election less than ``claim_holdoff_s`` ago (a robot still beside the obstacle
  when the election ends must not start another one for it: the support force carries it past).

Walk events (hit U, skip, resume at V) are returned for the run's log and the E_oa metric.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from netswarm.config import Scenario
from netswarm.config.obstacles import WalkerTopology
from netswarm.control.adaptive import weights_from_ratio
from netswarm.control.avoidance import (
    FREE,
    BoundaryEvent,
    BoundaryParams,
    BoundaryState,
    Following,
    apply_support_force,
    boundary_step,
    way_blocked,
)
from netswarm.control.forces import resultant_force, velocity_from_force
from netswarm.control.motion import ControlOutput, LeaderlessController
from netswarm.geometry.obstacles import Obstacles
from netswarm.geometry.paths import Path

__all__ = ["WALK_FLOOR", "ObstacleMotion", "WalkEvent"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

WALK_FLOOR = 0.05
"""``bounded`` walker topology: below this fraction of its guidance term beta_G |F_G| along the walk, the
walker is being held by its topology force. The fig10 sweep's walkers never come below 0.077 (seeds 1-3
of N = 10 and 30, 5207 walking rounds), so it acts only where a walk would stop: issue #13's box stall
falls to 0.000."""


@dataclass(frozen=True)
class WalkEvent:
    robot: int
    event: BoundaryEvent
    obstacle: int
    point: FloatArray
    along: FloatArray  # unit direction of the path segment the walk rejoins (RESUME) or leaves (HIT)


class ObstacleMotion:
    """Per-run state of the boundary walks; see the module docstring for what a round changes."""

    def __init__(self, scenario: Scenario, path: Path, obstacles: Obstacles) -> None:
        self.cfg = scenario
        self.path = path
        self.obstacles = obstacles
        self.params = BoundaryParams.from_config(scenario.obstacles, scenario.swarm.dimensions)
        self.detection_range_m = scenario.obstacles.detection_range_m
        self.walk: dict[int, BoundaryState] = {}
        # led_round[i, k]: robot i has gone round obstacle k under a temporary leader.
        self.led_round = np.zeros((scenario.swarm.n_robots, len(obstacles)), dtype=bool)
        self.holdoff_until_s = np.full(scenario.swarm.n_robots, -np.inf)
        # Distance each walker has covered since its last resume at V, or, if it has not hit anything
        # yet, since it became a walker (for the temporary leader's release); cleared at each hit.
        self.since_resume_m: dict[int, float] = {}
        self._last: dict[int, FloatArray] = {}

    def following(self, robot: int) -> bool:
        return isinstance(self.walk.get(robot, FREE), Following)

    def hold_off(self, robots: IntArray, now_s: float) -> None:
        """``robots`` just left an election: they start no new one for ``claim_holdoff_s``, while the
        support force carries the last of them past the obstacle the temporary leader went round."""
        self.holdoff_until_s[robots] = now_s + self.cfg.obstacles.claim_holdoff_s

    def encounters(self, believed: FloatArray, next_waypoint: IntArray, active: BoolArray,
                   now_s: float) -> BoolArray:
        """Robots with an obstacle within D that blocks the way to their next waypoint (the trigger of
        Algorithm 4.3): the straight way runs into it, or the waypoint lies within the standoff."""
        out = np.zeros(believed.shape[0], dtype=bool)
        near = self.obstacles.nearest(believed)
        wp = self.path.waypoints
        last = wp.shape[0] - 1
        ready = active & (near.distance_m <= self.detection_range_m) & (self.holdoff_until_s <= now_s)
        for i in np.flatnonzero(ready).tolist():
            k = int(near.index[i])
            if self.led_round[i, k]:
                continue  # it has been led round this obstacle already: no new election for it
            shape, goal = self.obstacles.shapes[k], wp[next_waypoint[i]]
            # A waypoint within the standoff is as blocked as one behind the wall: the support force
            # would hold the robot at D from it for ever (under local sensing: only what is in reach).
            out[i] = way_blocked(shape, believed[i], goal, self.params.standoff, next_waypoint[i] == last,
                                 self.params.sensing_range_m)
        return out

    def note_led(self, believed: FloatArray, in_election: BoolArray) -> None:
        """Robots following a temporary leader remember every obstacle they sense on the way round."""
        if not in_election.any():
            return
        dist, _ = self.obstacles.query_all(believed[in_election])
        self.led_round[in_election] |= dist <= self.detection_range_m

    def adjust(self, out: ControlOutput, believed: FloatArray, controller: LeaderlessController,
               walkers: IntArray, active: BoolArray) -> tuple[ControlOutput, list[WalkEvent]]:
        """Steer ``walkers`` round obstacles and hold every robot off them; returns the new output."""
        m = self.cfg.motion
        wp = self.path.waypoints
        f_g, f_rs = out.f_guidance.copy(), out.f_resultant.copy()
        events: list[WalkEvent] = []
        walking = set(walkers.tolist())
        for gone in [r for r in self.walk if r not in walking]:
            del self.walk[gone]  # a temporary leader that released: its walk is over
        for i in sorted(walking):
            if not active[i] or controller.arrived[i]:
                continue
            state = self.walk.get(i, FREE)
            nxt = state.target if isinstance(state, Following) else int(controller.next_waypoint[i])
            step = boundary_step(state, believed[i], wp, nxt, self.obstacles, self.params)
            self.walk[i] = step.state
            controller.next_waypoint[i] = step.next_index
            if i in self._last:
                self.since_resume_m[i] = self.since_resume_m.get(i, 0.0) + float(
                    np.linalg.norm(believed[i] - self._last[i]))
            self._last[i] = believed[i].copy()
            if step.event is not None and step.point is not None:
                k = step.state.obstacle if isinstance(step.state, Following) else \
                    int(self.obstacles.nearest(step.point).index[0])
                seg_end = wp[min(step.next_index, wp.shape[0] - 1)]
                seg_start = wp[max(step.next_index - 1, 0)]
                along = seg_end - seg_start
                along = along / max(float(np.linalg.norm(along)), 1e-12)
                events.append(WalkEvent(i, step.event, k, step.point, along))
                if step.event is BoundaryEvent.RESUME:
                    self.since_resume_m[i] = 0.0
                elif step.event is BoundaryEvent.HIT:
                    self.since_resume_m.pop(i, None)
            if step.direction is not None:
                cap = m.guidance_cap_m if m.guidance_cap_m is not None else 100.0
                f_g[i] = cap * step.direction
                bg, bt = weights_from_ratio(controller.beta_ratio[i : i + 1])
                f_t = self._walker_topology(i, out.f_topology[i])
                f_rs[i] = resultant_force(f_g[i : i + 1], f_t[None], bg, bt)[0]
        support = apply_support_force(f_rs, believed, self.obstacles, self.detection_range_m)
        if self.cfg.obstacles.walker_topology is WalkerTopology.BOUNDED:
            held = self._held_walkers(support.force, f_g, controller, walking, active)
            if held:
                for i in held:
                    # Followers the walk turns back into push the walker into the wall and back along
                    # it; their repulsion can balance its guidance exactly. Drop the push against the
                    # walk for this round: the walker moves on, its followers make way.
                    heading = f_g[i] / float(np.linalg.norm(f_g[i]))
                    f_t = self._walker_topology(i, out.f_topology[i])
                    f_t = f_t - min(float(f_t @ heading), 0.0) * heading
                    bg, bt = weights_from_ratio(controller.beta_ratio[i : i + 1])
                    f_rs[i] = resultant_force(f_g[i : i + 1], f_t[None], bg, bt)[0]
                support = apply_support_force(f_rs, believed, self.obstacles, self.detection_range_m)
        vel = velocity_from_force(support.force, m.v_max_mps, m.force_scale_m)
        if self.cfg.swarm.dimensions == 2:
            vel[:, 2] = 0.0
        vel[controller.arrived | ~active] = 0.0
        return ControlOutput(vel, f_g, out.f_topology, support.force, out.newly_arrived), events

    def _walker_topology(self, robot: int, f_t: FloatArray) -> FloatArray:
        """The walker's topology force as eq. (5) combines it with the walk: in 3-D without the part
        across the following plane. That part only pushes the walker out of its plane, where the walk's
        proportional correction balances it some metres off (13-33 m measured in issue #13's runs) and
        the walk misses V and U, which lie in the plane. A 2-D force has none (the plane is horizontal)."""
        st = self.walk.get(robot, FREE)
        if self.cfg.swarm.dimensions == 2 or not isinstance(st, Following) or \
                self.cfg.obstacles.walker_topology is WalkerTopology.FULL:
            return f_t
        up = st.plane_normal
        return f_t - float(f_t @ up) * up

    def _held_walkers(self, force: FloatArray, f_g: FloatArray, controller: LeaderlessController,
                      walking: set[int], active: BoolArray) -> list[int]:
        """Walkers following a boundary whose F_RS^1 along the walk is below ``WALK_FLOOR`` of their
        guidance term beta_G |F_G|: their topology force is holding the walk."""
        held = []
        for i in sorted(walking):
            if not active[i] or not self.following(i) or controller.arrived[i]:
                continue
            g = float(np.linalg.norm(f_g[i]))
            if g == 0.0:
                continue
            bg, _ = weights_from_ratio(controller.beta_ratio[i : i + 1])
            if float(force[i] @ f_g[i]) / g < WALK_FLOOR * float(bg[0]) * g:
                held.append(i)
        return held

    def released(self, robot: int) -> bool:
        """A temporary leader is done: it is not walking and has covered ``release_after_m`` since it
        resumed at V — or, a claimant whose walk never started, since it claimed."""
        covered = self.since_resume_m.get(robot)
        return covered is not None and not self.following(robot) and \
            covered >= self.cfg.obstacles.release_after_m
