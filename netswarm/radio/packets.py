"""Frozen payloads that travel through the medium.

The HELLO of Tables II-III carries the sender's id and its position *as it believes it* (GPS errors
included); the hierarchical index of Table III and the temporary-leader claim of Table IV ride in the same
packet, with the leader epoch that the robust hop-index rule uses to tell fresh information from stale,
and the readiness count and start time of the distributed travel start.
A ``NamedTuple`` is immutable and cheap to build, which matters at a million packets a run.
"""

from __future__ import annotations

from enum import IntEnum
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from netswarm.compiled import Twin

__all__ = ["HELLO_WIDTH", "NO_HOP", "Hello", "Role", "hello_rows"]

NO_HOP = -1
"""Hop index of a robot that knows no route to a leader (or runs leaderless)."""


class Role(IntEnum):
    LEADERLESS = 0
    LEADER = 1
    FOLLOWER = 2
    FAILED = 3


class Hello(NamedTuple):
    sender: int
    seq: int
    sent_at_s: float
    x_m: float
    y_m: float
    z_m: float
    role: int = Role.LEADERLESS
    hop_index: int = NO_HOP
    arrived: bool = False
    # The leader's epoch this robot's hop index derives from (protocol.hierarchy, robust rule); -1 when
    # none. Kept last so the table's column layout for the fields above never changes.
    leader_seq: int = -1
    # The temporary-leader election this robot belongs to (protocol.election): the leader it follows
    # (-1: none) and the election's epoch (> 0 active, -e: election e is over, 0: never in one).
    claim_leader: int = -1
    claim_epoch: int = 0
    # The distributed travel start (protocol.start): the sender's readiness count and the start time it
    # holds (inf: none yet). Oracle-started runs leave both at these values.
    ready_hops: int = 0
    start_at_s: float = float("inf")
    # The sender's own commanded velocity, for neighbours that dead-reckon (motion.neighbour_estimate).
    vx_mps: float = 0.0
    vy_mps: float = 0.0
    vz_mps: float = 0.0
    # The largest hop index heard of behind the sender (protocol.hierarchy.tail_hops); -1: none.
    tail_hops: int = -1
    # The longest link to the hierarchy heard of behind the sender (protocol.hierarchy.tail_stretch), m.
    stretch_m: float = 0.0
    # The control step whose state the fields above (beyond position) advertise: plug-in HELLO fields
    # (protocol.hello_fields) are the values the sender computed at that step.
    advert_step: int = -1


HELLO_WIDTH = len(Hello._fields)


def hello_rows(t_s: NDArray[np.float64], senders: NDArray[np.int64], seqs: NDArray[np.int64], *,
               t0_s: float, believed_m: NDArray[np.float64], velocity_mps: NDArray[np.float64],
               advertised: NDArray[np.float64], advert_step: int) -> NDArray[np.float64]:
    """Many HELLOs as rows of their fields in :class:`Hello`'s order (the batched medium's form).

    HELLO k is sent by ``senders[k]`` at ``t_s[k]`` within the control period that began at ``t0_s``:
    its position is the sender's believed position then (``believed_m`` at ``t0_s`` moved on by its
    held velocity, the same arithmetic as ``WorldState.believed_position_at``); ``advertised`` (N, 13)
    holds, per robot, the fields from ``role`` to ``stretch_m`` as this period's HELLOs carry them.
    """
    if Twin.use():
        return _hello_rows(t_s, senders, seqs, t0_s, believed_m, velocity_mps, advertised, advert_step)
    m = senders.shape[0]
    rows = np.empty((m, HELLO_WIDTH))
    rows[:, 0] = senders
    rows[:, 1] = seqs
    rows[:, 2] = t_s
    rows[:, 3:6] = believed_m.take(senders, axis=0) + \
        velocity_mps.take(senders, axis=0) * (t_s - t0_s)[:, None]
    rows[:, 6:HELLO_WIDTH - 1] = advertised.take(senders, axis=0)
    rows[:, HELLO_WIDTH - 1] = advert_step
    return rows


_hello_rows = Twin("hello_rows")
