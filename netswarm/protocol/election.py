"""Temporary-leader election for a leaderless swarm meeting an obstacle (paper §III-C-2, Algorithm 4.3).

The paper: "when a robot detects an obstacle, it proclaims itself as the temporary leader by broadcasting a
claim message if it has not received a similar claim from its one-hop neighbors. Any robot that receives a
claim message acts as a follower. If multiple robots broadcast the leadership claim simultaneously, the
robot with the largest ID is selected as the leader. Once the leader has been determined, it leads all of
the robots until they have bypassed the obstacle, at which point the swarm resumes its original movement."

Over a lossy, delayed channel a one-shot claim message can be lost, arrive late, or race another claim, so
netswarm carries the election as *soft state* in every HELLO, the way the hop index travels:

* every robot advertises ``(claim_leader, claim_epoch)``: the election it belongs to. ``claim_epoch > 0``
  is an active election, ``-e`` says "election e is over" (released), 0 means "never in one";
* an election is named by its epoch: a robot that claims starts epoch ``done + 1``, where ``done`` is the
  newest election it has seen finish, so an old claim still echoing in some table can never restart an
  election that has ended;
* claims are ordered by (epoch, leader id): a robot follows the best active claim it hears, a claimant
  that hears a better claim yields — so simultaneous claims resolve to the largest id, and the winning
  claim floods hop by hop as HELLOs are re-sent, whatever single packets are lost;
* the leader releases its election when it has bypassed the obstacle; "released e" floods the same way
  and every robot of election e returns to leaderless motion;
* the leader stamps a heartbeat that it advances every round, and followers relay the freshest one they
  heard (the HELLO's ``leader_seq``); a follower whose heartbeat has not advanced for ``lease_s`` (the
  leader failed, or the swarm split) gives the election up — the protocol's timeout, which bounds how
  long a lost claim or a lost release can keep two parts of the swarm under different leaders.
  Followers relaying each other's stale claim cannot keep it alive: only the leader advances the
  heartbeat. Giving up is private (it is not a release: it does not end the election for others), and a
  fresher heartbeat of the same election brings the robot back.

Within an election, followers take hop indices from the neighbours of the same election (Table III: the
temporary leader has index 0), bounded by ``max_index`` so they cannot count to infinity.

States, per robot: LEADERLESS (no active election) -> CLAIMANT/LEADER (claimed, still the best claim it
knows) or FOLLOWER (of the best claim heard) -> LEADERLESS again on release or lease expiry. Everything
here is a pure function of a robot's own table rows and own state, applied to all robots at once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from netswarm.radio.packets import NO_HOP

__all__ = ["ElectionState", "ElectionStep", "step_election"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

NO_LEADER = -1


@dataclass
class ElectionState:
    """What each robot knows about elections; index = robot id."""

    leader: IntArray  # temporary leader followed (itself when claiming), NO_LEADER when leaderless
    epoch: IntArray  # active election (> 0) or 0
    done: IntArray  # newest election its leader released, as far as this robot knows (0: none)
    abandoned: IntArray  # newest election this robot gave up by lease expiry (0: none)
    abandoned_beat: IntArray  # the heartbeat it had then: only a fresher one brings it back
    hop: IntArray  # hop index within the active election, NO_HOP outside one
    beat: IntArray  # freshest heartbeat of the robot's election heard (its own count when leading)
    beat_at_s: FloatArray  # when that heartbeat last advanced
    joined_at_s: FloatArray  # when the robot entered its current election

    @classmethod
    def empty(cls, n_robots: int) -> ElectionState:
        return cls(
            leader=np.full(n_robots, NO_LEADER, dtype=np.int64),
            epoch=np.zeros(n_robots, dtype=np.int64),
            done=np.zeros(n_robots, dtype=np.int64),
            abandoned=np.zeros(n_robots, dtype=np.int64),
            abandoned_beat=np.full(n_robots, -1, dtype=np.int64),
            hop=np.full(n_robots, NO_HOP, dtype=np.int64),
            beat=np.full(n_robots, -1, dtype=np.int64),
            beat_at_s=np.full(n_robots, -np.inf),
            joined_at_s=np.full(n_robots, np.nan),
        )

    def advertised(self) -> tuple[IntArray, IntArray, IntArray]:
        """The (claim_leader, claim_epoch, heartbeat) each robot puts in its HELLO."""
        active = self.epoch > 0
        return (np.where(active, self.leader, NO_LEADER).astype(np.int64),
                np.where(active, self.epoch, -self.done).astype(np.int64),
                np.where(active, self.beat, -1).astype(np.int64))

    def is_leader(self) -> BoolArray:
        return (self.epoch > 0) & (self.leader == np.arange(self.leader.shape[0]))


@dataclass(frozen=True)
class ElectionStep:
    """What one round changed, for the run's events and metrics."""

    claimed: IntArray  # robots that claimed leadership this round
    yielded: IntArray  # claimants that gave way to a better claim
    released: IntArray  # robots whose election ended this round (release heard, or own release)
    expired: IntArray  # followers that gave up an election nobody advertised for lease_s


def _best_per_owner(owner: IntArray, epoch: IntArray, leader: IntArray, n: int,
                    mask: BoolArray) -> tuple[IntArray, IntArray]:
    """Per robot, the best (epoch, leader) among its masked rows; (0, NO_LEADER) when none."""
    best_epoch = np.zeros(n, dtype=np.int64)
    best_leader = np.full(n, NO_LEADER, dtype=np.int64)
    if not mask.any():
        return best_epoch, best_leader
    o, e, ld = owner[mask], epoch[mask], leader[mask]
    # One combined key orders claims by epoch first, then by leader id.
    key = e * (n + 1) + (ld + 1)
    best = np.zeros(n, dtype=np.int64)
    np.maximum.at(best, o, key)
    has = best > 0
    best_epoch[has] = best[has] // (n + 1)
    best_leader[has] = best[has] % (n + 1) - 1
    return best_epoch, best_leader


def step_election(state: ElectionState, *, owner: IntArray, nb_claim_leader: IntArray,
                  nb_claim_epoch: IntArray, nb_beat: IntArray, nb_hop: IntArray, detects: BoolArray,
                  bypassed: BoolArray, alive: BoolArray, now_s: float, lease_s: float,
                  max_index: int) -> ElectionStep:
    """One election round for every robot, from its own table rows; updates ``state`` in place.

    ``owner``/``nb_*`` are the table rows (the neighbour's advertised claim and hop index); ``detects``
    marks robots that have an obstacle in their way, ``bypassed`` leaders that have gone round it.
    """
    n = state.leader.shape[0]
    ids = np.arange(n)
    # 1. Releases: any neighbour saying "election e is over" ends e (and anything older) for me.
    heard_done = np.zeros(n, dtype=np.int64)
    released_rows = nb_claim_epoch < 0
    np.maximum.at(heard_done, owner[released_rows], -nb_claim_epoch[released_rows])
    own_release = alive & (state.epoch > 0) & (state.leader == ids) & bypassed
    heard_done = np.where(alive, np.maximum(heard_done, np.where(own_release, state.epoch, 0)), 0)
    ends = (state.epoch > 0) & (heard_done >= state.epoch)
    state.done = np.maximum(state.done, heard_done)  # a failed robot learns nothing (heard_done 0)

    # 2. The best active claim heard that is newer than every election known to be over (or, for one
    # this robot gave up, that carries a fresher heartbeat than it last had).
    stale_abandoned = (nb_claim_epoch <= state.abandoned[owner]) & (
        nb_beat <= state.abandoned_beat[owner])
    active_rows = (nb_claim_epoch > 0) & (nb_claim_epoch > state.done[owner]) & ~stale_abandoned
    best_epoch, best_leader = _best_per_owner(owner, nb_claim_epoch, nb_claim_leader, n, active_rows)
    ended = ends.copy()
    state.epoch[ended] = 0
    state.leader[ended] = NO_LEADER

    mine = state.epoch * (n + 1) + (state.leader + 1)
    theirs = best_epoch * (n + 1) + (best_leader + 1)
    switch = alive & (theirs > mine) & (best_epoch > 0)
    yielded = np.flatnonzero(switch & (state.epoch > 0) & (state.leader == ids))
    joins = switch & ((state.epoch != best_epoch) | (state.leader != best_leader))
    state.joined_at_s[joins] = now_s
    state.epoch[switch] = best_epoch[switch]
    state.leader[switch] = best_leader[switch]
    state.beat[joins] = -1
    state.beat_at_s[joins] = now_s

    # 3. Claims: an obstacle in the way, no election of my own and none heard (Algorithm 4.3).
    claim = alive & detects & (state.epoch == 0)
    state.epoch[claim] = np.maximum(state.done[claim], state.abandoned[claim]) + 1
    state.leader[claim] = ids[claim]
    state.joined_at_s[claim] = now_s
    state.beat[claim] = -1

    # 4. Heartbeat: the leader advances its own; a follower keeps the freshest one relayed to it, and
    # gives the election up when it has not advanced for lease_s.
    same = (nb_claim_epoch > 0) & (nb_claim_epoch == state.epoch[owner]) & (
        nb_claim_leader == state.leader[owner])
    freshest = np.full(n, -1, dtype=np.int64)
    np.maximum.at(freshest, owner[same], nb_beat[same])
    leading = alive & (state.epoch > 0) & (state.leader == ids)
    advanced = (freshest > state.beat) | leading
    state.beat = np.where(leading, state.beat + 1, np.maximum(state.beat, freshest))
    state.beat_at_s[advanced] = now_s
    lapsed = alive & (state.epoch > 0) & ~leading & (now_s - state.beat_at_s > lease_s)
    state.abandoned[lapsed] = state.epoch[lapsed]
    state.abandoned_beat[lapsed] = state.beat[lapsed]
    state.epoch[lapsed] = 0
    state.leader[lapsed] = NO_LEADER

    # 5. Hop index within the election: the leader is 0, a follower 1 + the lowest of its same-election
    # neighbours, bounded so that a cut-off part of the swarm cannot count to infinity.
    same = (nb_claim_epoch > 0) & (nb_claim_epoch == state.epoch[owner]) & (
        nb_claim_leader == state.leader[owner]) & (nb_hop >= 0)
    low = np.full(n, np.iinfo(np.int64).max, dtype=np.int64)
    np.minimum.at(low, owner[same], nb_hop[same])
    hop = np.where(low < max_index, low + 1, NO_HOP)
    hop = np.where(state.epoch > 0, hop, NO_HOP)
    hop[(state.epoch > 0) & (state.leader == ids)] = 0
    state.hop = hop.astype(np.int64)
    state.joined_at_s[state.epoch == 0] = np.nan
    return ElectionStep(claimed=np.flatnonzero(claim), yielded=yielded,
                        released=np.flatnonzero(ended | own_release), expired=np.flatnonzero(lapsed))
