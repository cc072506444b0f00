"""The ``[leader]`` table: the leader case of §III-B (hop indices, Table III followers) and the robust
variants beyond the paper (docs/message-loss.md).
"""

from __future__ import annotations

from enum import StrEnum
from typing import Annotated, Literal

from pydantic import Field, model_validator

from netswarm.schema import (
    Float,
    Int,
    PositiveFloat,
    _Frozen,
)


class Strategy(StrEnum):
    """Who knows the path (paper §III-A, §III-B, Fig. 9).

    ``leaderless``: every robot knows P and runs Table II. ``hierarchical``: one leader knows P and runs
    Table II; followers run Table III (eq. 7: attraction only from lower hop indices). ``egalitarian``:
    the same leader, but followers treat all neighbours alike (eq. 4 over N(i), no guidance).
    """

    LEADERLESS = "leaderless"
    HIERARCHICAL = "hierarchical"
    EGALITARIAN = "egalitarian"


class HopRule(StrEnum):
    """How a follower derives its hop index from its table (``netswarm.protocol.hierarchy``).

    ``paper``: 1 + the lowest index in the table (§III-B). ``robust``: the same over entries whose leader
    epoch is fresh, dropping the index when the leader's epoch stops advancing or the index exceeds a bound.
    """

    PAPER = "paper"
    ROBUST = "robust"


class LeaderConfig(_Frozen):
    """The leader/follower organisation of §III-B and its hop-index protocol (docs/paper-notes.md).

    ``leader_id`` names the leader; without it the robot nearest the deployment's centroid leads (Fig. 5(a):
    "a leader located in the center"), or with ``choice = "front"`` the robot furthest along the path's
    first leg. ``leader_timeout_s``, ``epoch_window_s`` and ``max_hop_index`` (default N - 1) tune the
    robust rule only. ``leader_attraction`` (hierarchical only): ``"all"`` gives the leader eq. (4)'s
    attraction from every neighbour, ``"lower"`` eq. (7)'s set, neighbours with a lower index than the
    leader's 0 — none, so the leader feels guidance and repulsion only (docs/paper-notes.md).

    Beyond the paper, for lossy channels (docs/message-loss.md, "The leader case made robust"):
    ``leader_wait = "table"`` scales the leader's guidance force by how many neighbours its own table
    holds: all of it from ``wait_neighbours`` on, none with one or none — then it waits, held by its
    topology force alone — linear between (``"none"``, the paper: guidance whatever it hears).
    ``"depth"`` does that and also slows the leader when the swarm behind it grows deeper in hops (the
    tails of protocol.hierarchy) than ``wait_depth`` (default: the first depth heard in travel, plus two),
    to a stop two hops deeper; with ``wait_depth_patience_s``, a leader the depth has held still that
    long accepts one hop more (a chain of robots Rd apart is an equilibrium that need never grow
    shallower). ``"stretch"`` paces the leader by the longest link in the hierarchy
    behind it — each robot's distance to its nearest neighbour with a lower index, the longest of them
    flowing back to the leader in the HELLOs like the tails: full guidance below
    ``stretch_slow_fraction`` of radio.range_m, none from ``stretch_stop_fraction`` on, linear between,
    and none with an empty table; ``"depth_stretch"`` paces it by both, their shares multiplied.
    ``lost_follower = "heading"``: a follower that has lost the
    hierarchy (no hop index, or no neighbour that may attract it) keeps moving along its last heading,
    as a guidance force fading with time constant ``lost_heading_s`` (``"stop"``, the paper: it feels
    its neighbours' repulsion only and stands still). ``rear_attraction`` (hierarchical followers): the
    weight of the attraction from the neighbours eq. (7) leaves out — equal or higher hop index, the
    robots behind — 0 in the paper. ``rejoin = "roster"``: every robot gossips who it has heard of and
    where the leader was (protocol.roster); the leader waits while a member it once heard of has been
    silent for more than ``member_timeout_s`` (for at most ``rejoin_wait_s`` more: then it goes on
    without it), and a follower that has lost the hierarchy heads for the leader's last known position
    (``"none"``, the paper: neither). ``follower_stop = "settled"``: a follower also stops when every
    neighbour that attracts it (eq. (7)'s set) has arrived and its last command was a standstill (at
    most control.motion.SETTLED_FRACTION of v_max): a follower midway between two arrived robots, each just
    beyond the stopping distance, feels their pulls cancel and would otherwise stand there for ever
    (3 of 2,400 hierarchical Fig. 9 runs; docs/reproduction.md). ``"paper"``: Table III's rule 2 alone.
    ``leader_beta_min``: the least the leader's beta_G/beta_T may adapt to (None: adaptive.ratio_min, as
    for every robot). Table II lowers it while the topology is poor; a leader whose topology force then
    outweighs its guidance can be pushed backwards by followers ahead of it, and eq. (7)'s one-way
    attraction lets the whole group follow it away from P for good (3 of 2,400 hierarchical Fig. 9 runs).
    """

    strategy: Strategy = Strategy.LEADERLESS
    leader_id: Annotated[Int, Field(ge=0)] | None = None
    choice: Literal["centre", "front"] = "centre"
    hop_rule: HopRule = HopRule.ROBUST
    leader_timeout_s: PositiveFloat = 6.0
    epoch_window_s: PositiveFloat = 8.0
    max_hop_index: Annotated[Int, Field(ge=1)] | None = None
    leader_attraction: Literal["all", "lower"] = "all"
    leader_wait: Literal["none", "table", "depth", "stretch", "depth_stretch"] = "none"
    stretch_slow_fraction: Annotated[Float, Field(gt=0.0, lt=1.0)] = 0.95
    stretch_stop_fraction: Annotated[Float, Field(gt=0.0, le=1.0)] = 0.99
    wait_depth: Annotated[Int, Field(ge=1, le=1_000_000)] | None = None
    wait_neighbours: Annotated[Int, Field(ge=2, le=1000)] = 3
    wait_depth_patience_s: PositiveFloat | None = None
    lost_follower: Literal["stop", "heading"] = "stop"
    lost_heading_s: PositiveFloat = 30.0
    rear_attraction: Annotated[Float, Field(ge=0.0, le=1.0)] = 0.0
    rejoin: Literal["none", "roster"] = "none"
    member_timeout_s: PositiveFloat = 10.0
    rejoin_wait_s: PositiveFloat = 300.0
    follower_stop: Literal["paper", "settled"] = "paper"
    leader_beta_min: PositiveFloat | None = None

    @model_validator(mode="after")
    def _stretch_band(self) -> LeaderConfig:
        if self.stretch_stop_fraction <= self.stretch_slow_fraction:
            raise ValueError(f"stretch_stop_fraction: must be > stretch_slow_fraction "
                             f"({self.stretch_slow_fraction})")
        return self
