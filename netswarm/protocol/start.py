"""Travel start without an oracle: the swarm decides, over its own HELLOs, that initialisation is over.

The paper starts travel once "the network is biconnected" (§IV-A) — a fact about the whole true graph
that no robot can observe. ``run.start = "flood"`` (the default; ``"oracle"`` keeps the paper's global
test, in ``sim.py``) replaces it with a rule every robot performs from what it holds itself:

1. **Local readiness.** Robot i is *ready* when it has settled at least once since ``run.init_min_s``
   (its own speed was at most a tenth of V_max — the oracle's test, applied to i alone) and has at least
   two neighbours in its table now (a robot with one neighbour hangs on a cut vertex, so two is the local
   necessary condition of biconnectivity). Settling is remembered, not re-tested every round: under
   loss a settled robot's speed keeps crossing the threshold as entries lapse and return, and each
   crossing would reset the count around it (at 30 % Bernoulli loss, N = 20-30 swarms then never
   counted to N - 1 before the deadline: 59 of 59 seeds).
2. **Readiness spreads.** Each HELLO carries a count h: 0 for a robot that is not ready, else one more
   than the smallest count in its own table, capped at H (``run.start_hops``, default N - 1). A count of
   h means "no robot within h - 1 hops of me is unready, as far as I have heard"; H = N - 1 hops reach
   every robot of a connected swarm of N, so a robot that counts to H has heard, indirectly, from all.
3. **The start order floods.** The first robot to count to H sets a start time ``start_delay_s`` ahead
   (the robots share GPS time) and advertises it; every robot adopts the earliest start time it hears
   and advertises that in turn. Each robot starts travel at its start time, or at once if the order
   reaches it late. Every robot also holds the mission's deadline ``run.init_max_s`` and starts there
   whatever it has heard, as the oracle does.

The rule can start a swarm that is not biconnected (degree two everywhere is necessary, not sufficient)
and it starts later than the oracle (the count climbs about one per HELLO period); both are measured in
``docs/paper-notes.md`` ("Travel start"). Pure numpy over the table view; ``sim.py`` calls it once a
control round.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from netswarm.protocol.neighbours import TableView

__all__ = ["StartProtocol", "StartRound", "readiness_counts"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

MIN_DEGREE = 2
"""Neighbours a robot needs in its table to call itself ready: biconnectivity's local condition."""


def readiness_counts(owner: IntArray, neighbour_count: IntArray, ready: BoolArray, cap: int) -> IntArray:
    """Step 2's count for every robot: 0 if not ``ready``, else 1 + the smallest count among its own
    table rows (``neighbour_count``, aligned with ``owner``), capped at ``cap``."""
    n = ready.shape[0]
    smallest = np.full(n, cap, dtype=np.int64)
    np.minimum.at(smallest, owner, neighbour_count)
    return np.where(ready, np.minimum(smallest + 1, cap), 0)


@dataclass(frozen=True)
class StartRound:
    """What one round of the start protocol did."""

    ordered: IntArray  # robots that set a start time of their own this round (step 3)
    started: IntArray  # robots whose travel starts now


class StartProtocol:
    """Every robot's start state, vectorised; row i is robot i's own and is built from its table only."""

    def __init__(self, n_robots: int, *, settle_speed_mps: float, min_s: float, deadline_s: float,
                 delay_s: float, hops: int) -> None:
        self.n = n_robots
        self.settle_speed_mps = settle_speed_mps
        self.min_s = min_s
        self.deadline_s = deadline_s
        self.delay_s = delay_s
        self.hops = hops
        self.ready_hops = np.zeros(n_robots, dtype=np.int64)  # advertised count (step 2)
        self.start_at_s = np.full(n_robots, np.inf)  # advertised start time (step 3); inf: none yet
        self.started = np.zeros(n_robots, dtype=bool)
        self.started_at_s = np.full(n_robots, np.nan)
        self.settled = np.zeros(n_robots, dtype=bool)  # has settled at least once (step 1)

    def update(self, view: TableView, own_speed_mps: FloatArray, alive: BoolArray,
               now_s: float) -> StartRound:
        """One round: readiness, counts, orders, adoption, start. ``own_speed_mps[i]`` is robot i's own
        commanded speed; ``view`` the tables as they stand this round."""
        n = self.n
        degree = np.bincount(view.owner, minlength=n)
        if now_s >= self.min_s:
            self.settled |= own_speed_mps <= self.settle_speed_mps
        ready = alive & self.settled & (degree >= MIN_DEGREE)
        counts = readiness_counts(view.owner, view.ready_hops, ready, self.hops)
        # A started robot is past initialisation: it holds nobody back.
        self.ready_hops = np.where(self.started, self.hops, counts)
        waiting = alive & ~self.started
        ordered = waiting & np.isinf(self.start_at_s) & (self.ready_hops >= self.hops)
        self.start_at_s[ordered] = now_s + self.delay_s
        heard = np.full(n, np.inf)
        np.minimum.at(heard, view.owner, view.start_at_s)
        self.start_at_s = np.where(waiting, np.minimum(self.start_at_s, heard), self.start_at_s)
        if now_s >= self.deadline_s:
            self.start_at_s[waiting] = np.minimum(self.start_at_s[waiting], now_s)
        newly = np.flatnonzero(waiting & (self.start_at_s <= now_s))
        self.started[newly] = True
        self.started_at_s[newly] = now_s
        return StartRound(np.flatnonzero(ordered), newly)
