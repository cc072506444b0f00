"""Protocol metrics of the hierarchical organisation (paper §III-B): are the hop indices right?

The paper states that "the hierarchical index of a robot is the length of the shortest path, in terms of
number of hops, from the robot to the leader robot". Only the metrics may check that against ground
truth: at every control round the true hop distance to the leader is a breadth-first search on the true
Rc-graph (the same graph the medium uses to decide who can hear whom), and each robot's believed index
is compared with it (``NO_HOP`` is correct exactly for a robot the leader cannot reach).

* ``hop_correct_fraction`` — over the travel phase, the fraction of (round, live follower) samples whose
  index equals the true distance;
* ``hop_settle_s`` — the first round (simulation clock, HELLOs start at 0) at which every live robot's
  index is right: how long the indices take to settle after start;
* ``lost_leader_max`` / ``lost_leader_final`` — live followers with no index (``NO_HOP``), worst round of
  the travel phase and at the end;
* ``hop_phantom_steps`` — rounds in which some follower holds a finite index although the true graph
  has no path to the leader: the signature of an index loop (count to infinity) — the indices of such
  robots can only have come from each other;
* ``hop_index_max`` — the largest index any robot held; above N - 1 it cannot be a shortest path;
* ``leader_front_s`` — travel-clock time at which the leader is first the frontmost live robot along P
  (true progress, ``geometry.paths.progress_m``): Fig. 5's "the leader is moving to the front of the
  swarm gradually" and is there by t = 145 s. NaN if it never gets there.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import shortest_path

from netswarm.geometry.paths import Path, progress_m
from netswarm.metrics.sets import GraphMemo
from netswarm.radio.packets import NO_HOP

__all__ = ["HopMetricsAccumulator", "true_hop_distances"]

# Above this many robots the search runs on a scipy sparse graph instead of a dense N x N matrix.
_DENSE_MAX = 256

IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


def true_hop_distances(n_robots: int, src: IntArray, dst: IntArray, alive: BoolArray,
                       leader: int) -> IntArray:
    """Hops from ``leader`` to every robot on the graph of live robots with edges (src, dst)."""
    out = np.full(n_robots, NO_HOP, dtype=np.int64)
    if not alive[leader]:
        return out
    keep = alive[src] & alive[dst]
    if n_robots > _DENSE_MAX:
        graph = coo_matrix((np.ones(int(keep.sum())), (src[keep], dst[keep])),
                           shape=(n_robots, n_robots)).tocsr()
        d = shortest_path(graph, directed=False, unweighted=True, indices=leader)
        reach = np.isfinite(d)
        out[reach] = d[reach].astype(np.int64)
        return out
    # Breadth-first search on a dense adjacency matrix: at paper scale (N <= a few hundred) building a
    # scipy sparse graph every control round cost more than the whole control round (profiled: 37 % of a
    # hierarchical N = 30 run); a frontier step here is one row gather and one any().
    adj = np.zeros((n_robots, n_robots), dtype=bool)
    adj[src[keep], dst[keep]] = True
    adj |= adj.T
    out[leader] = 0
    frontier = np.zeros(n_robots, dtype=bool)
    frontier[leader] = True
    unseen = np.ones(n_robots, dtype=bool)
    unseen[leader] = False
    hops = 0
    while True:
        frontier = adj[frontier].any(axis=0) & unseen
        if not frontier.any():
            return out
        hops += 1
        out[frontier] = hops
        unseen &= ~frontier


class HopMetricsAccumulator:
    """Running hop-index statistics; O(N) state."""

    def __init__(self, n_robots: int, leader: int, path: Path) -> None:
        self.n = n_robots
        self.leader = leader
        self.path = path
        self.progress = np.zeros(n_robots)
        self.travel_start_s = math.nan
        self.front_s = math.nan
        self.samples = 0
        self.correct = 0
        self.settle_s = math.nan
        self.lost_max = 0
        self.lost_last = 0
        self.phantom_steps = 0
        self.index_max = 0
        self._truth: GraphMemo[IntArray] = GraphMemo()

    def observe(self, now_s: float, hop: IntArray, alive: BoolArray, src: IntArray, dst: IntArray,
                true_pos: NDArray[np.float64], *, travelling: bool) -> None:
        # A breadth-first search every round was 5 % of an egalitarian Fig. 9 run; the true graph
        # usually stays the same from one round to the next.
        truth = self._truth.get(src, dst, alive,
                                lambda: true_hop_distances(self.n, src, dst, alive, self.leader))
        followers = alive.copy()
        followers[self.leader] = False
        right = hop == truth
        if math.isnan(self.settle_s) and bool(right[alive].all()):
            self.settle_s = now_s
        self.index_max = max(self.index_max, int(hop[alive].max(initial=0)))
        phantom = followers & (hop != NO_HOP) & (truth == NO_HOP)
        self.phantom_steps += int(bool(phantom.any()))
        lost = int((followers & (hop == NO_HOP)).sum())
        self.lost_last = lost
        if travelling and math.isnan(self.front_s):
            if math.isnan(self.travel_start_s):
                self.travel_start_s = now_s
            # Last round's progress is the hint: it keeps a closed circle's S and T apart.
            self.progress = progress_m(self.path, true_pos, hint_m=self.progress)
            if alive[self.leader] and self.progress[self.leader] >= self.progress[followers].max(initial=0.0):
                self.front_s = now_s - self.travel_start_s
        if travelling:
            self.samples += int(followers.sum())
            self.correct += int((right & followers).sum())
            self.lost_max = max(self.lost_max, lost)

    def finish(self) -> dict[str, Any]:
        """The RunMetrics fields this accumulator owns."""
        return {
            "hop_correct_fraction": self.correct / self.samples if self.samples else math.nan,
            "hop_settle_s": self.settle_s,
            "lost_leader_max": self.lost_max,
            "lost_leader_final": self.lost_last,
            "hop_phantom_steps": self.phantom_steps,
            "hop_index_max": self.index_max,
            "leader_front_s": self.front_s,
        }
