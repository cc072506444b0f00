"""A leader and its followers (paper §III-B, eq. 7, Table III), and the egalitarian baseline of Fig. 9.

* **Leader** — "the only robot that is aware of the preplanned path P". It runs Table II unchanged:
  guidance (eq. 1), topology from all of its neighbours (eqs. 2-4), resultant (eq. 5), speed (eq. 6),
  both self-adaptive ratios.
* **Follower, hierarchical** — no guidance force. Eq. (7):
  F_RS = F_T = alpha_A sum_{j in N(i), l_j < l_i} f_A(i,j) + alpha_R sum_{j in N(i)} f_R(i,j):
  attraction only from table entries whose advertised hop index is *strictly* lower than the follower's
  own (equal indices are peers, not guides), repulsion from every entry. A follower whose own index is
  ``NO_HOP`` (it has lost the leader) counts as infinitely far: any entry that advertises an index
  attracts it, the best a lost robot can do. Only alpha_A/alpha_R adapts (Table III lists Th1, Th2,
  Delta1 only); beta plays no part since F_RS = F_T.
* **Follower, egalitarian** — the same, except that every neighbour attracts (eq. 4 over all of N(i)):
  the followers of [17], [18] treat all neighbours alike.

Both read only their own table rows, their own believed position and their own hop index. Followers do not
know T, so they stop only by rule 2 of the stopping rule (``control.motion``): an arrived neighbour in
their own table within ``stop_distance_m``. The stop therefore starts at the leader, the one robot that
can tell it has reached T, and spreads back through the swarm over the radio. During initialisation
every robot, leader included, feels the full topology force of eq. (4), as in the leaderless case.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from netswarm.config import Scenario, Strategy
from netswarm.control.adaptive import neighbour_distance_stats, update_ratios, weights_from_ratio
from netswarm.control.forces import (
    guidance_force,
    lane_guidance_force,
    pair_forces,
    resultant_force,
    sum_by_owner,
    topology_force,
    velocity_from_force,
)
from netswarm.control.motion import (
    ControlOutput,
    LeaderlessController,
    advance_waypoints,
    repair_lonely_edges,
)
from netswarm.geometry.paths import Path
from netswarm.protocol.neighbours import TableView
from netswarm.radio.packets import NO_HOP

__all__ = ["FollowerController", "RoleController", "attraction_mask", "attraction_rows"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


def attraction_rows(owner: IntArray, neighbour_hop: IntArray, own_hop: IntArray,
                    follower: BoolArray) -> BoolArray:
    """Which table rows may attract their owner: eq. (7) for rows owned by a (hierarchical) follower —
    advertised index known and strictly below the owner's own, any known index for an owner without one
    — and every row (eq. (4)) for everyone else."""
    mine = own_hop[owner]
    lower = (neighbour_hop != NO_HOP) & ((mine == NO_HOP) | (neighbour_hop < mine))
    return lower | ~follower[owner]


def attraction_mask(owner: IntArray, neighbour_hop: IntArray, own_hop: IntArray, leader: int,
                    strategy: Strategy) -> BoolArray:
    """The attraction set of eq. (7) (or eq. (4)) for a swarm with one fixed ``leader``.

    The leader and egalitarian followers: every row. Hierarchical followers: rows whose advertised index
    is known and strictly below the owner's own; an owner without an index takes any known index.
    """
    if strategy is not Strategy.HIERARCHICAL:
        return np.ones(owner.shape[0], dtype=bool)
    follower = np.ones(own_hop.shape[0], dtype=bool)
    follower[leader] = False
    return attraction_rows(owner, neighbour_hop, own_hop, follower)


class RoleController(LeaderlessController):
    """Table II for robots that know the path, Table III for followers — roles may change every round.

    ``is_leader``/``is_follower`` (per robot) and ``hop_index`` are arrays the caller owns and may update
    between rounds: a fixed leader (§III-B) or a temporary one elected at an obstacle (Algorithm 4.3).
    A robot that is neither runs Table II (leaderless). ``egalitarian`` followers take attraction from
    every neighbour.
    """

    def __init__(self, scenario: Scenario, path: Path, hop_index: IntArray, *,
                 egalitarian: bool = False) -> None:
        super().__init__(scenario, path)
        self.hop_index = hop_index
        self.egalitarian = egalitarian
        self.is_leader = np.zeros(self.n, dtype=bool)
        self.is_follower = np.zeros(self.n, dtype=bool)
        # Robots that know P keep their waypoint index current even while they follow (a leaderless
        # swarm following a temporary leader); a follower of §III-B knows nothing of P.
        self.knows_path = np.ones(self.n, dtype=bool)
        self.attracting: BoolArray = np.zeros(0, dtype=bool)

    def step(self, believed: FloatArray, view: TableView, *, travelling: bool,
             active: BoolArray) -> ControlOutput:
        m = self.cfg.motion
        n = self.n
        wp = self.path.waypoints
        rd, rc = m.desired_distance_m, self.cfg.radio.range_m

        own = believed[view.owner]
        diff = view.position - own
        dist = np.sqrt(np.einsum("ij,ij->i", diff, diff))
        f_a_edge, f_r_edge = pair_forces(own, view.position, desired_m=rd, range_m=rc,
                                         repulsion_m3=m.repulsion_m3, law=m.attraction,
                                         spring_gain=m.spring_gain, diff=diff, dist=dist)
        if not travelling and self.cfg.run.init_repair:
            repair_lonely_edges(view, own, diff, dist, f_a_edge, f_r_edge, n, self.cfg)
        if travelling and not self.egalitarian:
            self.attracting = attraction_rows(view.owner, view.hop_index, self.hop_index, self.is_follower)
        else:
            self.attracting = np.ones(view.size, dtype=bool)
        sum_a = sum_by_owner(view.owner, f_a_edge * self.attracting[:, None], n)
        sum_r = sum_by_owner(view.owner, f_r_edge, n)

        guided = ~self.is_follower  # robots that know P: the leader and leaderless robots
        if self.cfg.adaptive.enabled and travelling:
            avr, sd, _ = neighbour_distance_stats(view.owner, dist, n)
            alpha, beta = update_ratios(avr, sd, self.alpha_ratio, self.beta_ratio, self.cfg.adaptive,
                                        rd, rc)
            self.alpha_ratio = alpha
            # Table III adapts alpha only; beta_G/beta_T belongs to robots with a guidance force.
            self.beta_ratio = np.where(guided, beta, self.beta_ratio)
        alpha_a, alpha_r = weights_from_ratio(self.alpha_ratio)
        f_t = topology_force(sum_a, sum_r, alpha_a, alpha_r)

        f_g = np.zeros((n, 3))
        f_rs = f_t.copy()
        newly = np.zeros(0, dtype=np.int64)
        if travelling:
            know = np.flatnonzero(self.knows_path)
            self.next_waypoint[know] = advance_waypoints(
                believed[know], self.next_waypoint[know], wp, rule=m.waypoint_rule,
                radius_m=m.waypoint_radius_m)
            lead = np.flatnonzero(guided)
            nxt = self.next_waypoint[lead]
            if m.lateral_gain >= 1.0:
                f_g[lead] = guidance_force(believed[lead], wp[nxt], m.guidance_cap_m)
            else:
                f_g[lead] = lane_guidance_force(believed[lead], wp[nxt - 1], wp[nxt], m.lateral_gain,
                                                m.guidance_cap_m)
            beta_g, beta_t = weights_from_ratio(self.beta_ratio[lead])
            f_rs[lead] = resultant_force(f_g[lead], f_t[lead], beta_g, beta_t)
            newly = self._arrivals(believed, view, dist, active)
        vel = velocity_from_force(f_rs, m.v_max_mps, m.force_scale_m)
        if self.cfg.swarm.dimensions == 2:
            vel[:, 2] = 0.0
        vel[self.arrived | ~active] = 0.0
        return ControlOutput(vel, f_g, f_t, f_rs, newly)

    def _at_destination(self, believed: FloatArray) -> BoolArray:
        # Only robots that know the path can tell they are at T (rule 1); followers stop by rule 2.
        return super()._at_destination(believed) & ~self.is_follower

    def _near_arrived(self, view: TableView, dist: FloatArray) -> BoolArray:
        # A follower closes on an arrived neighbour by the spring alone, whose pull vanishes at Rd: it
        # would approach Rd for ever and never be within it. So a follower stops within Th1 beyond
        # ``stop_distance_m`` — Table II's own tolerance for "at the desired distance".
        slack = np.where(self.is_follower[view.owner], self.cfg.adaptive.th1_m, 0.0)
        near = np.zeros(self.n, dtype=bool)
        close = view.arrived & (dist <= self.stop_distance_m + slack)
        near[view.owner[close]] = True
        return near


class FollowerController(RoleController):
    """Table II for the leader and Table III (or the egalitarian rule) for every follower, vectorised.

    ``hop_index`` is the array the hierarchy protocol updates in place; row i is robot i's own index.
    """

    def __init__(self, scenario: Scenario, path: Path, leader: int, hop_index: IntArray) -> None:
        if scenario.leader.strategy is Strategy.LEADERLESS:
            raise ValueError("FollowerController needs leader.strategy hierarchical or egalitarian")
        super().__init__(scenario, path, hop_index,
                         egalitarian=scenario.leader.strategy is Strategy.EGALITARIAN)
        self.strategy = scenario.leader.strategy
        self.leader = leader
        self.is_leader[leader] = True
        self.is_follower[:] = True
        self.is_follower[leader] = False
        # Followers do not know P: their waypoint index stays at its initial value and is never read.
        self.knows_path[:] = False
        self.knows_path[leader] = True
