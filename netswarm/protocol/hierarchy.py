"""Hop-index propagation: the hierarchical organisation of paper §III-B (Fig. 2, Table III Thread B).

The paper: "The hierarchical index of the leader is set to be 0 ... For a single robot i, if the lowest
hierarchical index of its neighbors is w, then l_i = w + 1." Over a lossy channel, with table entries that
expire, this is a distance-vector protocol, and inherits its failure: when the leader's side of the swarm
is cut off, robots keep deriving indices from each other's stale ones, and the indices loop and count up
without bound ("count to infinity"), so a robot with no route to the leader still believes it has one.

Two rules, both pure functions of a robot's own table rows and own state:

* ``paper`` (:func:`paper_hop_indices`): l_i = 1 + min over the table entries that carry an index;
  ``NO_HOP`` when none does. Exactly the printed rule.
* ``robust`` (:func:`robust_hop_indices`), DSDV-style: the leader stamps every HELLO with an *epoch*
  that it advances every control round, and each follower advertises the epoch of the entry its index
  came from. A follower counts an entry only if its epoch is within ``window`` of the freshest epoch the
  follower has ever heard, and only while that freshest epoch keeps advancing (it advanced within
  ``timeout_s`` on the follower's own clock); an index above ``max_index`` (N - 1 by default: no
  shortest path in an N-robot graph is longer) is dropped. Cut off from the leader, epochs freeze, so
  within ``timeout_s`` every robot on the far side drops to ``NO_HOP`` instead of counting up, and an
  index can never exceed ``max_index``.

Indices are recomputed at every control round from the freshly flushed tables (the paper updates "on
every HELLO received"; nothing reads the index in between, so the two agree at every point it is read).

Beyond the paper, the HELLO also carries each robot's *tail* (:func:`tail_hops`): the largest hop index
it has heard of behind it — its own, or the tail of a neighbour with a larger index than its own. Tails
flow back up the hierarchy, so the leader's tail is the swarm's depth in hops as far as news of it has
reached the leader; ``leader.leader_wait = "depth"`` paces the leader by it (control.follower).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from netswarm.config import HopRule
from netswarm.protocol.neighbours import TableView
from netswarm.radio.packets import NO_HOP

__all__ = ["HopIndexProtocol", "RobustHopState", "choose_leader", "lowest_per_owner", "paper_hop_indices",
           "robust_hop_indices", "tail_hops"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

_NONE = np.iinfo(np.int64).max


def _behind(owner: IntArray, nbr_hop: IntArray, own_hop: IntArray) -> BoolArray:
    """Rows from neighbours behind their owner in the hierarchy: both indexed, the neighbour's larger."""
    mine = own_hop[owner]
    return (mine != NO_HOP) & (nbr_hop != NO_HOP) & (nbr_hop > mine)


def tail_hops(owner: IntArray, nbr_hop: IntArray, nbr_tail: IntArray, own_hop: IntArray) -> IntArray:
    """Each robot's tail: the largest of its own index and the tails its table rows advertise from
    neighbours whose index is larger than its own (the robots behind it). ``NO_HOP`` robots have none."""
    tail = own_hop.copy()
    behind = _behind(owner, nbr_hop, own_hop)
    np.maximum.at(tail, owner[behind], nbr_tail[behind])
    return tail


def lowest_per_owner(owner: IntArray, value: IntArray, n_robots: int, mask: BoolArray) -> IntArray:
    """Per robot, the smallest ``value`` among its own rows selected by ``mask``; ``NO_HOP`` if none."""
    low = np.full(n_robots, _NONE, dtype=np.int64)
    np.minimum.at(low, owner[mask], value[mask])
    return np.where(low == _NONE, NO_HOP, low)


def paper_hop_indices(owner: IntArray, hop_index: IntArray, n_robots: int, leader: int) -> IntArray:
    """§III-B literally: l_leader = 0; l_i = 1 + min_j l_j over i's entries with an index, else NO_HOP."""
    low = lowest_per_owner(owner, hop_index, n_robots, hop_index >= 0)
    hop = np.where(low >= 0, low + 1, NO_HOP).astype(np.int64)
    hop[leader] = 0
    return hop


@dataclass
class RobustHopState:
    """Per-robot memory of the robust rule: the freshest leader epoch heard, and when (own clock)."""

    best_epoch: IntArray
    best_epoch_at_s: FloatArray

    @classmethod
    def empty(cls, n_robots: int) -> RobustHopState:
        return cls(np.full(n_robots, -1, dtype=np.int64), np.full(n_robots, -math.inf))


def robust_hop_indices(owner: IntArray, hop_index: IntArray, leader_epoch: IntArray, n_robots: int,
                       leader: int, state: RobustHopState, *, now_s: float, timeout_s: float,
                       window: int, max_index: int) -> tuple[IntArray, IntArray]:
    """The robust rule for one round; updates ``state`` in place and returns (hop, advertised epoch).

    The leader's own row of the result is (0, -1): its epoch is stamped by :class:`HopIndexProtocol`.
    """
    cand = (hop_index >= 0) & (leader_epoch >= 0)
    heard = np.full(n_robots, -1, dtype=np.int64)
    np.maximum.at(heard, owner[cand], leader_epoch[cand])
    newer = heard > state.best_epoch
    state.best_epoch[newer] = heard[newer]
    state.best_epoch_at_s[newer] = now_s
    # The leader is reachable only while its epoch keeps advancing: a frozen epoch means cut off.
    fresh = now_s - state.best_epoch_at_s <= timeout_s
    valid = cand & fresh[owner] & (leader_epoch >= state.best_epoch[owner] - window)
    low = lowest_per_owner(owner, hop_index, n_robots, valid)
    hop = np.where(low >= 0, low + 1, NO_HOP).astype(np.int64)
    hop[hop > max_index] = NO_HOP
    # Advertise the epoch of the route actually used (the freshest among the lowest-index entries),
    # never a fresher one heard on a longer route: an index is only as fresh as its source.
    on_route = valid & (hop_index == low[owner]) & (hop[owner] >= 0)
    epoch = np.full(n_robots, -1, dtype=np.int64)
    np.maximum.at(epoch, owner[on_route], leader_epoch[on_route])
    hop[leader] = 0
    epoch[leader] = -1
    return hop, epoch


class HopIndexProtocol:
    """Every robot's hop index and advertised epoch, recomputed each control round from its table.

    ``hop`` and ``epoch`` are updated in place, so the HELLO builder can hold references to them.
    """

    def __init__(self, n_robots: int, leader: int, rule: HopRule, *, control_period_s: float,
                 timeout_s: float, window_s: float, max_index: int, range_m: float = math.inf) -> None:
        self.n = n_robots
        self.leader = leader
        self.rule = rule
        self.timeout_s = timeout_s
        # The leader's epoch advances once a control round; the window is given in seconds.
        self.window = max(1, math.ceil(window_s / control_period_s))
        self.max_index = max_index
        self.hop = np.full(n_robots, NO_HOP, dtype=np.int64)
        self.hop[leader] = 0
        self.epoch = np.full(n_robots, -1, dtype=np.int64)
        self.tail = np.full(n_robots, NO_HOP, dtype=np.int64)
        self.stretch_m = np.zeros(n_robots)
        self.range_m = range_m
        self.rounds = 0
        self.state = RobustHopState.empty(n_robots)

    def update(self, view: TableView, now_s: float, believed: FloatArray | None = None) -> None:
        """One round: the leader advances its epoch; every follower re-derives its index from its table,
        its tail and — given its own ``believed`` position — its stretch (without it, stretches stay 0)."""
        if self.rule is HopRule.PAPER:
            self.hop[:] = paper_hop_indices(view.owner, view.hop_index, self.n, self.leader)
        else:
            epochs = view.leader_seq
            if epochs.shape[0] != view.size:  # a hand-built view without epochs: nothing is fresh
                epochs = np.full(view.size, -1, dtype=np.int64)
            hop, epoch = robust_hop_indices(
                view.owner, view.hop_index, epochs, self.n, self.leader, self.state, now_s=now_s,
                timeout_s=self.timeout_s, window=self.window, max_index=self.max_index)
            self.hop[:] = hop
            self.epoch[:] = epoch
        self.epoch[self.leader] = self.rounds
        self.rounds += 1
        if view.tail_hops.shape[0] == view.size:  # hand-built views carry no tails
            self.tail[:] = tail_hops(view.owner, view.hop_index, view.tail_hops, self.hop)
        if believed is not None and view.stretch_m.shape[0] == view.size:
            d = np.sqrt(((view.position - believed[view.owner]) ** 2).sum(axis=1))
            link = link_lengths(view.owner, view.hop_index, d, self.hop, self.n, self.range_m)
            self.stretch_m[:] = tail_stretch(view.owner, view.hop_index, view.stretch_m, self.hop, link)


def tail_stretch(owner: IntArray, nbr_hop: IntArray, nbr_stretch: FloatArray, own_hop: IntArray,
                 link_m: FloatArray) -> FloatArray:
    """Each robot's stretch: the longest of its own link to the hierarchy (``link_m``) and the stretches
    its table rows advertise from neighbours behind it (larger index), as :func:`tail_hops` does for
    hops. ``NO_HOP`` robots have none (0)."""
    stretch = np.where(own_hop != NO_HOP, link_m, 0.0)
    behind = _behind(owner, nbr_hop, own_hop)
    np.maximum.at(stretch, owner[behind], nbr_stretch[behind])
    return stretch


def link_lengths(owner: IntArray, nbr_hop: IntArray, distance_m: FloatArray, own_hop: IntArray,
                 n_robots: int, broken_m: float) -> FloatArray:
    """Each robot's link to the hierarchy: the distance to its nearest table row with a lower index
    than its own (for the leader, index 0: its nearest row); 0 without one."""
    mine = own_hop[owner]
    up = (mine != NO_HOP) & (nbr_hop != NO_HOP) & ((nbr_hop < mine) | (mine == 0))
    link = np.full(n_robots, np.inf)
    np.minimum.at(link, owner[up], distance_m[up])
    # An index without a row to hold it by (the rows expired; the index outlives them until the leader
    # timeout): the link has broken — the longest stretch there is.
    link[~np.isfinite(link)] = broken_m
    link[own_hop == NO_HOP] = 0.0
    return link


def choose_leader(positions: FloatArray, waypoints: FloatArray, *, leader_id: int | None,
                  choice: str) -> int:
    """The robot that leads: ``leader_id`` if given; else the one nearest the deployment's centroid
    (``centre``, Fig. 5(a)) or the one furthest along the path's first leg (``front``).

    This is the operator designating a leader before the run, so it may look at the deployment.
    """
    if leader_id is not None:
        return leader_id
    if choice == "front" and waypoints.shape[0] > 1:
        leg = waypoints[1] - waypoints[0]
        return int(np.argmax(positions @ leg))
    offset = positions - positions.mean(axis=0)
    return int(np.argmin(np.einsum("ij,ij->i", offset, offset)))
