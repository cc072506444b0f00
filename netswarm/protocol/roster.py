"""The roster: who is still with the swarm, and where the leader was — gossiped in the HELLOs.

Beyond the paper (``leader.rejoin = "roster"``; docs/message-loss.md, "Rejoin"). Under bursty loss the
leader case of §III-B splits: the tail of the hierarchy falls out of range, its robots lose their hop
indices (protocol.hierarchy), and nothing in Table III brings them back — the leader does not know
they are gone, and they do not know where the swarm went. The roster gives both sides what they lack,
from what each robot heard and nothing else:

* Every robot keeps, for every robot j, the send time of the freshest HELLO of j it knows of — heard
  itself, or heard of in a neighbour's HELLO — and advertises the whole vector in its own HELLO; a
  receiver keeps the elementwise maximum. This is a heartbeat flood (the "last heard" vectors of
  gossip-based membership protocols): idempotent, so redundant paths never double-count, and a value
  is only ever as fresh as a HELLO that really crossed the swarm.
* Every robot also keeps the leader's position with its send time, the freshest it knows, the same way.

The leader then sees a member it once heard of go silent (no news for ``member_timeout_s``) and waits
for it (control.follower), up to ``rejoin_wait_s`` (a robot that failed never returns, and the mission
goes on without it); a follower cut off from the hierarchy heads for the leader's last known position
instead of standing still.

A HELLO carries the sender's vector as of its last control round, like every other advertised field
(``Hello.advert_step``): the roster keeps each round's vectors while a table row may still name that
round, so what a receiver merges is exactly what its neighbour sent. The cost is what a real HELLO
would carry: N send times (2 bytes each as ages in tenths of a second) and a position — 56 bytes at
N = 20 — and an N x N state, so the roster is for swarms of tens to hundreds, not 100,000.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from netswarm.protocol.hello_fields import first_step_kept
from netswarm.protocol.neighbours import TableView

__all__ = ["Roster"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


class Roster:
    """Every robot's roster (heard-of times of every member) and its freshest fix of the leader.

    ``heard_s[i, j]``: the send time of the freshest HELLO of robot j that robot i knows of (-inf: never
    heard of). ``leader_position[i]`` and ``leader_heard_s[i]``: robot i's freshest fix of the leader and
    the send time of the HELLO it came from (-inf: none). All are updated in place by :meth:`update`.
    """

    def __init__(self, n_robots: int, leader: int, horizon_steps: int) -> None:
        self.n = n_robots
        self.leader = leader
        self.horizon_steps = horizon_steps
        self.heard_s = np.full((n_robots, n_robots), -math.inf)
        self.leader_position = np.zeros((n_robots, 3))
        self.leader_heard_s = np.full(n_robots, -math.inf)
        # step -> (heard_s, leader_position, leader_heard_s) as every robot advertised them that step.
        self._sent: dict[int, tuple[FloatArray, FloatArray, FloatArray]] = {}
        self._last = 0
        self.t_s = -math.inf  # the time of the last update

    def update(self, view: TableView, now_s: float, step: int, believed: FloatArray) -> None:
        """One control round: merge what every robot's table rows carried, stamp each robot's own entry,
        and keep the result as what the HELLOs of ``step`` advertise. ``believed``: own GPS fixes."""
        owner, sender, sent = view.owner, view.neighbour, view.sent_at_s
        steps = view.advert_step if view.advert_step.shape[0] == view.size else np.full(view.size, -1)
        # A neighbour's own HELLO says it was alive when it sent it.
        np.maximum.at(self.heard_s, (owner, sender), sent)
        from_leader = sender == self.leader
        self._take_leader(owner[from_leader], sent[from_leader], view.position[from_leader])
        for k in np.unique(steps).tolist():
            adv = self._sent.get(k)
            if adv is None:  # sent before the first round, or delayed beyond the horizon: no roster
                continue
            rows = np.flatnonzero(steps == k)
            heard, pos, pos_s = adv
            np.maximum.at(self.heard_s, owner[rows], heard[sender[rows]])
            self._take_leader(owner[rows], pos_s[sender[rows]], pos[sender[rows]])
        idx = np.arange(self.n)
        self.heard_s[idx, idx] = now_s
        self.leader_heard_s[self.leader] = now_s
        self.leader_position[self.leader] = believed[self.leader]
        self._sent[step] = (self.heard_s.copy(), self.leader_position.copy(), self.leader_heard_s.copy())
        self._last = step
        self.t_s = now_s
        self._forget(steps)

    def _take_leader(self, owner: IntArray, heard_s: FloatArray, position: FloatArray) -> None:
        """Each owner keeps the freshest of its own fix and the candidates offered to it."""
        if owner.shape[0] == 0:
            return
        # Freshest candidate per owner: sort by (owner, time) and take each owner's last.
        order = np.lexsort((heard_s, owner))
        o = owner[order]
        last = np.flatnonzero(np.r_[o[1:] != o[:-1], True])
        best = order[last]
        who = owner[best]
        newer = heard_s[best] > self.leader_heard_s[who]
        who, best = who[newer], best[newer]
        self.leader_heard_s[who] = heard_s[best]
        self.leader_position[who] = position[best]

    def _forget(self, steps: IntArray) -> None:
        keep_from = first_step_kept(steps, self._last, self.horizon_steps)
        for k in [s for s in self._sent if s < keep_from]:
            del self._sent[k]

    def missing(self, robot: int, now_s: float, *, timeout_s: float, wait_s: float) -> IntArray:
        """The members ``robot`` has heard of that went silent more than ``timeout_s`` ago but less than
        ``timeout_s + wait_s`` ago: the ones it still waits for."""
        age = now_s - self.heard_s[robot]
        return np.flatnonzero((age > timeout_s) & (age <= timeout_s + wait_s))
