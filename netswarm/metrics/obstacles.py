"""Obstacle metrics (paper §IV-C, eqs. 10-11) and the election's protocol metrics (Algorithm 4.3).

Safety, on true positions (only the metrics see ground truth):

* ``robots_inside_obstacle`` — robots that were ever inside an obstacle at a control step (must be 0);
* ``obstacle_clearance_min_m`` — the closest any robot came to an obstacle surface.

Efficiency, eqs. (10)-(11): E_oa = L_opt / L with L_opt = theta (R_obs + D), the arc from U to V on the
circle of radius R_obs + D. U is the (temporary) leader's hit point and V the point where its walk
resumes; U is that of the robot whose walk resumes at V, not of a claimant that hit first and then yielded
in the election. theta is the angle from U to V around the cylinder's axis in the direction of the hand
rule. Two readings of L, both reported as means over completed bypasses of cylinders:

* ``obstacle_efficiency_walker`` — L is the distance the walking leader travelled from its U to its V:
  the path eqs. (10)-(11) and Fig. 10(a) describe (L_opt is the length of that robot's optimal U -> V arc);
* ``obstacle_efficiency_swarm`` — L is the mean distance the live robots travelled over the whole bypass
  process, which "starts from the moment that at least one robot encounters an obstacle and ends when all
  robots bypass it": from the leader's U until every live robot is past V (beyond the plane through V
  across the path there) or has arrived.

``obstacle_efficiency`` is the walker reading, the default (the one figures and sweeps use): the ratio
compares the optimal U -> V path with the U -> V path actually travelled, whereas the swarm window's mean
also counts the way the front travels on past V while the tail catches up, which grows with the swarm's
length however well the obstacle was walked round. See docs/paper-notes.md, "Obstacle-avoidance
efficiency E_oa". ``bypasses`` counts the completed bypasses of every shape (sphere, cylinder, box); E_oa
needs a circle's radius, so it is defined for cylinders only (NaN when none was bypassed).

``topology_stability_bypass`` is S_ta (eq. 9, read as in :mod:`netswarm.metrics`) over only the control
rounds inside completed bypass windows, pooled (Fig. 13(a) compares stability "in the whole process of
obstacle avoidance"); NaN when there was no bypass. A window's rounds run from the one after its walker's
U (the hit round's change is measured against the round before) to the one in which every robot is past
V, the same span as the swarm reading's travel. The window opens at the winner's U, known only at V, so
the accumulator marks the run's eq. (9) counts (``MetricsAccumulator.stability_mark``) at every walker's U
and takes the winner's difference when the bypass completes.

Election (leaderless swarms), from the robots' roles: ``election_claims`` (claims made),
``election_competing_max`` (most robots acting as temporary leader at one round), ``election_converge_s``
(first claim until one leader remains and every live robot is in the election, mean over elections),
``election_return_s`` (the leader's release until every robot is leaderless again, mean).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from netswarm.config import Scenario
from netswarm.config.obstacles import HandRule
from netswarm.geometry.obstacles import Cylinder, Obstacles, bypass_angle_rad, obstacle_avoidance_efficiency
from netswarm.metrics import MetricsAccumulator
from netswarm.radio.packets import Role

__all__ = ["ObstacleMetricsAccumulator"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


@dataclass
class _Hit:
    """A walker's hit point U on ``obstacle``, with every robot's odometer then and the eq. (9) counts at
    the end of that round (set by the round's :meth:`ObstacleMetricsAccumulator.observe`)."""

    obstacle: int
    u: FloatArray
    odometer_m: FloatArray
    stability_mark: tuple[IntArray, int] | None = None


@dataclass
class _Bypass:
    """A walk that resumed at V: from its walker's U until every live robot is past V."""

    obstacle: int
    u: FloatArray
    odometer_start_m: FloatArray
    v: FloatArray
    along: FloatArray  # path direction at V
    walker_m: float  # the distance the walker travelled from its U to V
    stability_mark: tuple[IntArray, int]  # eq. (9) counts at U


@dataclass
class ObstacleMetricsAccumulator:
    """Fed once per control step (true state) and with the walk and election events."""

    obstacles: Obstacles
    detection_range_m: float
    counterclockwise: bool | None
    n_robots: int
    inside_ever: BoolArray = field(init=False)
    clearance_min_m: float = math.inf
    hits: dict[int, _Hit] = field(default_factory=dict)  # walker -> its latest U
    open: list[_Bypass] = field(default_factory=list)
    completed: int = 0
    window_changes: IntArray = field(init=False)  # eq. (9)'s sum over bypass windows, per robot
    window_rounds: int = 0  # and their Q
    efficiencies_walker: list[float] = field(default_factory=list)
    efficiencies_swarm: list[float] = field(default_factory=list)
    claims: int = 0
    competing_max: int = 0
    converge_s: list[float] = field(default_factory=list)
    return_s: list[float] = field(default_factory=list)
    _first_claim_s: float = math.nan
    _release_s: float = math.nan

    def __post_init__(self) -> None:
        self.inside_ever = np.zeros(self.n_robots, dtype=bool)
        self.window_changes = np.zeros(self.n_robots, dtype=np.int64)

    @classmethod
    def for_scenario(cls, scenario: Scenario, obstacles: Obstacles) -> ObstacleMetricsAccumulator:
        """The accumulator a run of ``scenario`` keeps (and a reader of its log rebuilds)."""
        hand = scenario.obstacles.hand_rule
        # theta is swept the way the walk goes: left-hand counterclockwise; "shorter": the smaller angle.
        ccw = None if hand is HandRule.SHORTER else hand is HandRule.LEFT
        return cls(obstacles, scenario.obstacles.detection_range_m, ccw, scenario.swarm.n_robots)

    # ------------------------------------------------------------------------------ walk events
    def on_hit(self, robot: int, obstacle: int, u: FloatArray, odometer_m: FloatArray) -> None:
        """``robot`` started walking round ``obstacle`` at U. Every walker's U is kept: when two claimants
        hit at once, the one that yields never resumes, and the bypass is the winner's, from its own U."""
        self.hits[robot] = _Hit(obstacle, np.array(u, dtype=float), odometer_m.copy())

    def on_resume(self, robot: int, v: FloatArray, along: FloatArray, odometer_m: FloatArray) -> None:
        """``robot``'s walk ended at V: the bypass of the obstacle it hit, from its U, opens (unless one of
        that obstacle is still under way)."""
        hit = self.hits.pop(robot, None)
        if hit is None or hit.stability_mark is None or any(b.obstacle == hit.obstacle for b in self.open):
            return
        walked = float(odometer_m[robot] - hit.odometer_m[robot])
        self.open.append(_Bypass(hit.obstacle, hit.u, hit.odometer_m, np.array(v, dtype=float),
                                 np.array(along, dtype=float), walked, hit.stability_mark))

    # ------------------------------------------------------------------------------ per step
    def observe(self, true_pos: FloatArray, alive: BoolArray, odometer_m: FloatArray,
                arrived: BoolArray, stability: MetricsAccumulator) -> None:
        """One control round of travel, after ``stability`` (the run's accumulator) has observed it."""
        for hit in self.hits.values():
            if hit.stability_mark is None:
                hit.stability_mark = stability.stability_mark()
        near = self.obstacles.nearest(true_pos)
        d = near.distance_m[alive]
        if d.shape[0]:
            self.clearance_min_m = min(self.clearance_min_m, float(d.min()))
        self.inside_ever |= (near.distance_m < 0.0) & alive
        done: list[_Bypass] = []
        for b in self.open:
            # A robot that has stopped at the destination has bypassed the obstacle too.
            past = (((true_pos - b.v) @ b.along) >= 0.0) | arrived
            if past[alive].all():
                done.append(b)
                self.completed += 1
                changes, rounds = stability.stability_mark()
                self.window_changes += changes - b.stability_mark[0]
                self.window_rounds += rounds - b.stability_mark[1]
                shape = self.obstacles.shapes[b.obstacle]
                if isinstance(shape, Cylinder):
                    travel = float(np.mean((odometer_m - b.odometer_start_m)[alive]))
                    theta = bypass_angle_rad(shape.centre, b.u, b.v, counterclockwise=self.counterclockwise)
                    for lst, length in ((self.efficiencies_walker, b.walker_m),
                                        (self.efficiencies_swarm, travel)):
                        if length > 0.0:
                            lst.append(obstacle_avoidance_efficiency(
                                shape.radius_m, self.detection_range_m, theta, length))
        self.open = [b for b in self.open if b not in done]

    def observe_election(self, t_s: float, *, claimed: int, role: IntArray, alive: BoolArray,
                         released: bool) -> None:
        """One election round, from what every robot's role says (so a log reader can replay it):
        ``claimed`` claims were made, ``released`` whether a temporary leader released its election."""
        self.claims += claimed
        if claimed and math.isnan(self._first_claim_s):
            self._first_claim_s = t_s
        live = role[alive]
        leaders = int(np.count_nonzero(live == int(Role.LEADER)))
        in_election = (live == int(Role.LEADER)) | (live == int(Role.FOLLOWER))
        self.competing_max = max(self.competing_max, leaders)
        if not math.isnan(self._first_claim_s) and leaders == 1 and bool(in_election.all()):
            self.converge_s.append(t_s - self._first_claim_s)
            self._first_claim_s = math.nan
        if released and math.isnan(self._release_s):
            self._release_s = t_s
        if not math.isnan(self._release_s) and not bool(in_election.any()):
            self.return_s.append(t_s - self._release_s)
            self._release_s = math.nan

    # ------------------------------------------------------------------------------ results
    def _window_stability(self) -> float:
        if not self.completed:
            return math.nan
        if self.window_rounds <= 0:
            return 1.0
        return float(np.mean(1.0 - self.window_changes / self.window_rounds))

    def finish(self) -> dict[str, Any]:
        def mean(xs: list[float]) -> float:
            return float(np.mean(xs)) if xs else math.nan

        return {
            "robots_inside_obstacle": int(self.inside_ever.sum()),
            "obstacle_clearance_min_m": self.clearance_min_m,
            "bypasses": self.completed,
            "obstacle_efficiency": mean(self.efficiencies_walker),
            "obstacle_efficiency_walker": mean(self.efficiencies_walker),
            "obstacle_efficiency_swarm": mean(self.efficiencies_swarm),
            "topology_stability_bypass": self._window_stability(),
            "election_claims": self.claims,
            "election_competing_max": self.competing_max,
            "election_converge_s": mean(self.converge_s),
            "election_return_s": mean(self.return_s),
        }
