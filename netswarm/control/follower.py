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
from netswarm.control.adaptive import weights_from_ratio
from netswarm.control.forces import guidance_force, resultant_force
from netswarm.control.motion import (
    SETTLED_FRACTION,
    ControlOutput,
    LeaderlessController,
)
from netswarm.geometry.paths import Path
from netswarm.protocol.neighbours import TableView
from netswarm.protocol.roster import Roster
from netswarm.radio.packets import NO_HOP

__all__ = ["FollowerController", "RoleController", "attraction_mask", "attraction_rows"]

WAIT_DEPTH_SPARE = 2
"""Hops the swarm may deepen beyond the depth the leader first hears of before it slows
(``leader.leader_wait = "depth"`` without ``wait_depth``)."""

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
    every neighbour. The round itself is :meth:`LeaderlessController.step`; this class supplies the
    attraction set of eq. (7).
    """

    def __init__(self, scenario: Scenario, path: Path, hop_index: IntArray, *,
                 egalitarian: bool = False) -> None:
        super().__init__(scenario, path)
        self.hop_index = hop_index
        self.egalitarian = egalitarian
        self.rear_weight = scenario.leader.rear_attraction
        # Leaders attracted by eq. (4) over all neighbours (True) or by eq. (7)'s set, l_j < 0 (False).
        self.leader_attracted = True
        # Which rows attracted their owner in the last round (eq. (7)); all of them before travel.
        self.attracting: BoolArray = np.zeros(0, dtype=bool)

    def _attraction(self, view: TableView, f_a_edge: FloatArray, travelling: BoolArray) -> FloatArray:
        # Rows whose owner is still initialising keep eq. (4): every neighbour attracts.
        rows_travel = travelling[view.owner]
        if not self.egalitarian and rows_travel.any():
            self.attracting = attraction_rows(view.owner, view.hop_index, self.hop_index,
                                              self.is_follower) | ~rows_travel
        else:
            self.attracting = np.ones(view.size, dtype=bool)
        if not self.leader_attracted:
            # The leader's rule is the same under both strategies (Fig. 9 compares the followers' rules).
            self.attracting &= ~(self.is_leader[view.owner] & rows_travel)
        if self.rear_weight > 0.0:
            # A weaker pull from the rows eq. (7) leaves out (neighbours behind in the hierarchy), so a
            # follower does not leave the robots behind it.
            rear = ~self.attracting & self.is_follower[view.owner] & rows_travel
            return f_a_edge * np.where(rear, self.rear_weight, self.attracting.astype(float))[:, None]
        return f_a_edge * self.attracting[:, None]


class FollowerController(RoleController):
    """Table II for the leader and Table III (or the egalitarian rule) for every follower, vectorised.

    ``hop_index`` is the array the hierarchy protocol updates in place; row i is robot i's own index.
    ``leader.leader_wait`` and ``leader.lost_follower`` switch on the rules beyond the paper (see
    :class:`netswarm.config.LeaderConfig`); both read only the robot's own table and own past commands.
    """

    def __init__(self, scenario: Scenario, path: Path, leader: int, hop_index: IntArray,
                 tail: IntArray | None = None, stretch: FloatArray | None = None,
                 roster: Roster | None = None) -> None:
        if scenario.leader.strategy is Strategy.LEADERLESS:
            raise ValueError("FollowerController needs leader.strategy hierarchical or egalitarian")
        super().__init__(scenario, path, hop_index,
                         egalitarian=scenario.leader.strategy is Strategy.EGALITARIAN)
        self.strategy = scenario.leader.strategy
        self.leader = leader
        lc = scenario.leader
        self.leader_attracted = lc.leader_attraction == "all"
        self.leader_wait = lc.leader_wait
        # The leader's own tail (protocol.hierarchy.tail_hops), updated in place by the protocol.
        self.tail = tail if tail is not None else np.full(self.n, NO_HOP, dtype=np.int64)
        self.wait_depth: int | None = lc.wait_depth
        self._depth_waited_s = 0.0  # how long the depth limit has held the leader still (its patience)
        # The leader's stretch (protocol.hierarchy.tail_stretch), updated in place by the protocol.
        self.stretch = stretch if stretch is not None else np.zeros(self.n)
        self.lost_heading = lc.lost_follower == "heading"
        # leader.rejoin = "roster": the gossiped roster and leader fixes (protocol.roster), updated in
        # place by the protocol each round before the controller reads them.
        self.roster = roster
        # Lost followers' memory (lost_follower = "heading"): last heading while on the hierarchy, and
        # how long each has been lost.
        self.heading = np.zeros((self.n, 3))
        self.lost_s = np.zeros(self.n)
        # follower_stop = "settled": each robot's last commanded speed (none yet: infinity).
        self.settled_stop = lc.follower_stop == "settled"
        self.settled_mps = SETTLED_FRACTION * scenario.motion.v_max_mps
        self.last_speed = np.full(self.n, np.inf)
        self.is_leader[leader] = True
        self.is_follower[:] = True
        self.is_follower[leader] = False
        # Followers do not know P: their waypoint index stays at its initial value and is never read.
        self.knows_path[:] = False
        self.knows_path[leader] = True

    def step(self, believed: FloatArray, view: TableView, *, travelling: bool | BoolArray,
             active: BoolArray) -> ControlOutput:
        out = super().step(believed, view, travelling=travelling, active=active)
        if self.settled_stop:
            self.last_speed = np.sqrt(np.einsum("ij,ij->i", out.velocity, out.velocity))
        return out

    def _arrivals(self, believed: FloatArray, view: TableView, dist: FloatArray,
                  active: BoolArray) -> IntArray:
        newly = super()._arrivals(believed, view, dist, active)
        if not self.settled_stop:
            return newly
        # Nothing will move a follower any more once every neighbour that attracts it has stopped and
        # it stands still itself: it is as close to them as eq. (7) brings it (this round's set, which
        # _attraction worked out earlier in the round).
        attracting = self.attracting
        pulls = np.bincount(view.owner, weights=attracting, minlength=self.n)
        stopped = np.bincount(view.owner, weights=attracting & view.arrived, minlength=self.n)
        settled = (active & ~self.arrived & self.is_follower & (pulls > 0) & (stopped == pulls)
                   & (self.last_speed <= self.settled_mps))
        extra = np.flatnonzero(settled)
        if extra.shape[0] == 0:
            return newly
        self.arrived[extra] = True
        return np.union1d(newly, extra)

    def _bound_ratios(self) -> None:
        floor = self.cfg.leader.leader_beta_min
        if floor is not None and self.beta_ratio[self.leader] < floor:
            # The robot that knows P never lets its topology force outweigh its guidance by more than the
            # floor allows (leader.leader_beta_min); its adaptation goes on from there.
            self.beta_ratio[self.leader] = floor

    def _scale_guidance(self, f_g: FloatArray, view: TableView) -> None:
        if self.roster is not None and self.waiting_for().shape[0]:
            # A member the leader has heard of has gone silent: wait for it, held by the topology force
            # alone, while the lost ones head for where the leader was (_lost_guidance).
            f_g[self.leader] = 0.0
            return
        if self.leader_wait == "none":
            return
        if self.leader_wait == "stretch":
            f_g[self.leader] *= self._stretch_share(view)
            return
        share = self._table_share(view)
        if self.leader_wait in ("depth", "depth_stretch"):
            share *= self._depth_share()
        f_g[self.leader] *= share
        if self.leader_wait == "depth_stretch":
            f_g[self.leader] *= self._stretch_share(view)

    def _table_share(self, view: TableView) -> float:
        # The leader moves on only as fast as its own table says its followers are with it. One
        # neighbour is a chain's end, not a swarm: full guidance from wait_neighbours on, none with one
        # or none, linear between.
        k = self.cfg.leader.wait_neighbours
        degree = int(np.count_nonzero(view.owner == self.leader))
        return min(1.0, max(0.0, (degree - 1) / (k - 1)))

    def _depth_share(self) -> float:
        depth = int(self.tail[self.leader])
        if self.wait_depth is None and depth > 0:
            # The depth it first hears of in travel, with two hops to spare: what a compact swarm
            # spans (one hop to spare made N = 20 wait so often under bursty loss that one of six
            # seeds never arrived in 6,000 s; an explicit wait_depth overrides it).
            self.wait_depth = depth + WAIT_DEPTH_SPARE
        if self.wait_depth is not None and depth > self.wait_depth:
            # The swarm has stretched: slow down, and wait once it is two hops deeper than that.
            share = max(0.0, 1.0 - (depth - self.wait_depth) / 2.0)
            patience = self.cfg.leader.wait_depth_patience_s
            if share == 0.0 and patience is not None:
                # A chain of robots each Rd from the next is an equilibrium of eq. (7): it need never
                # grow shallower, and a leader that waits for it waits for ever. After ``patience`` of
                # waiting, accept one hop more.
                self._depth_waited_s += self.cfg.motion.control_period_s
                if self._depth_waited_s >= patience:
                    self.wait_depth += 1
                    self._depth_waited_s = 0.0
            return share
        self._depth_waited_s = 0.0
        return 1.0

    def _stretch_share(self, view: TableView) -> float:
        # The longest link between any robot and the hierarchy ahead of it, as the tails of
        # protocol.hierarchy report it: full guidance while it is short of stretch_slow_fraction Rc,
        # none from stretch_stop_fraction Rc on (and none with an empty table), linear between.
        lc, rc = self.cfg.leader, self.cfg.radio.range_m
        if not (view.owner == self.leader).any():
            return 0.0
        lo, hi = lc.stretch_slow_fraction * rc, lc.stretch_stop_fraction * rc
        return min(1.0, max(0.0, (hi - float(self.stretch[self.leader])) / (hi - lo)))

    def waiting_for(self) -> IntArray:
        """The members the leader waits for (``leader.rejoin = "roster"``): heard of, then silent for more
        than ``member_timeout_s`` but not yet ``rejoin_wait_s`` more. Empty without a roster."""
        if self.roster is None:
            return np.zeros(0, dtype=np.int64)
        lc = self.cfg.leader
        return self.roster.missing(self.leader, self.roster.t_s, timeout_s=lc.member_timeout_s,
                                   wait_s=lc.rejoin_wait_s)

    def _lost_guidance(self, believed: FloatArray, view: TableView, f_g: FloatArray, f_rs: FloatArray,
                       f_t: FloatArray, travelling: BoolArray) -> None:
        if not (self.lost_heading or self.roster is not None):
            return
        # The hierarchy's gradient at each follower: towards the centroid of the rows that may attract it
        # (eq. (7)'s set: its lower-index neighbours). Lost: a travelling follower with no such row.
        w = self.attracting.astype(float)
        count = np.bincount(view.owner, weights=w, minlength=self.n)
        lost = self.is_follower & travelling & (count == 0)
        on = self.is_follower & travelling & (count > 0)
        if on.any():
            centroid = np.stack([np.bincount(view.owner, weights=w * view.position[:, k], minlength=self.n)
                                 for k in range(3)], axis=1)[on] / count[on][:, None]
            toward = centroid - believed[on]
            norm = np.sqrt(np.einsum("ij,ij->i", toward, toward))
            ok = norm > 1e-9
            rows = np.flatnonzero(on)[ok]
            self.heading[rows] = toward[ok] / norm[ok][:, None]
        period = self.cfg.motion.control_period_s
        self.lost_s = np.where(lost, self.lost_s + period, 0.0)
        cap = self.cfg.motion.guidance_cap_m or 100.0
        if self.roster is not None:
            # Rejoin: head for the leader's last known position (eq. (1) with that fix as the waypoint),
            # where the leader waits for the missing; without a fix, the heading rule below.
            fixed = lost & np.isfinite(self.roster.leader_heard_s)
            home = np.flatnonzero(fixed)
            if home.shape[0]:
                f_g[home] = guidance_force(believed[home], self.roster.leader_position[home], cap)
                beta_g, beta_t = weights_from_ratio(self.beta_ratio[home])
                f_rs[home] = resultant_force(f_g[home], f_t[home], beta_g, beta_t)
            lost = lost & ~fixed
            if not self.lost_heading:
                return
        idx = np.flatnonzero(lost & (np.abs(self.heading).sum(axis=1) > 0.0))
        if idx.shape[0] == 0:
            return
        # Keep going the way the hierarchy last pointed, fading: a guidance force of eq. (1)'s cap.
        fade = np.exp(-self.lost_s[idx] / self.cfg.leader.lost_heading_s)
        f_g[idx] = self.heading[idx] * (cap * fade)[:, None]
        beta_g, beta_t = weights_from_ratio(self.beta_ratio[idx])
        f_rs[idx] = resultant_force(f_g[idx], f_t[idx], beta_g, beta_t)
