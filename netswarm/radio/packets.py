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

__all__ = ["NO_HOP", "Hello", "Role"]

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
