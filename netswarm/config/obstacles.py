"""Scenario schema for obstacles (paper §III-C, Table IV, Table V "a circle with diameter 600 m").

TOML::

    [obstacles]
    detection_range_m = 260.0          # D; the paper's Fig. 10(b) runs D = Rd
    hand_rule = "left"                 # Fig. 3(b), Fig. 6(d): the left-hand rule
    [[obstacles.shapes]]
    kind = "cylinder"                  # the paper's circle: a vertical cylinder, infinite in z by default
    centre = [5000.0, 0.0, 0.0]
    radius_m = 300.0

These models are ``Scenario.obstacles``; they use the frozen base of :mod:`netswarm.schema` and the
one-line ``field: rule`` messages of :mod:`netswarm.config`. :func:`check_obstacles` is the cross-field
rule the scenario applies: no obstacle may cover the source (the swarm is deployed there) or contain the
destination (no robot could arrive).
"""

from __future__ import annotations

import math
from enum import StrEnum
from typing import Annotated, Literal

import numpy as np
from pydantic import Field, model_validator

from netswarm.geometry.obstacles import Box, Cylinder, Shape, Sphere
from netswarm.schema import Float, NonNegativeFloat, PositiveFloat, Vector3, _Frozen

__all__ = [
    "BoxObstacle",
    "CylinderObstacle",
    "FollowPlane",
    "HandRule",
    "ObstacleConfig",
    "ObstaclesConfig",
    "RejoinRule",
    "SphereObstacle",
    "WalkerTopology",
    "check_obstacles",
]


class SphereObstacle(_Frozen):
    kind: Literal["sphere"] = "sphere"
    centre: Vector3
    radius_m: PositiveFloat

    def shape(self) -> Shape:
        """The geometric shape (``netswarm.geometry.obstacles``, which takes plain values)."""
        return Sphere(np.asarray(self.centre, dtype=float), self.radius_m)


class CylinderObstacle(_Frozen):
    """A vertical cylinder about ``centre``'s (x, y); capped to [z_min_m, z_max_m] where given."""

    kind: Literal["cylinder"] = "cylinder"
    centre: Vector3
    radius_m: PositiveFloat
    z_min_m: Float | None = None
    z_max_m: Float | None = None

    @model_validator(mode="after")
    def _caps(self) -> CylinderObstacle:
        if self.z_min_m is not None and self.z_max_m is not None and self.z_max_m <= self.z_min_m:
            raise ValueError(f"z_max_m: must be > z_min_m ({self.z_min_m})")
        return self

    def shape(self) -> Shape:
        lo = -math.inf if self.z_min_m is None else self.z_min_m
        hi = math.inf if self.z_max_m is None else self.z_max_m
        return Cylinder(np.asarray(self.centre, dtype=float), self.radius_m, lo, hi)


class BoxObstacle(_Frozen):
    """A box of edge lengths ``size_m`` about ``centre``, turned ``yaw_deg`` degrees about the vertical."""

    kind: Literal["box"] = "box"
    centre: Vector3
    size_m: tuple[PositiveFloat, PositiveFloat, PositiveFloat]
    yaw_deg: Float = 0.0

    def shape(self) -> Shape:
        return Box(np.asarray(self.centre, dtype=float), 0.5 * np.asarray(self.size_m, dtype=float),
                   math.radians(self.yaw_deg))


ObstacleConfig = Annotated[SphereObstacle | CylinderObstacle | BoxObstacle, Field(discriminator="kind")]


class HandRule(StrEnum):
    """Which hand keeps contact with the obstacle while the leader walks its boundary (Fig. 3(b)).

    ``left``: the obstacle stays on the leader's left (counterclockwise round a cylinder, seen from
    above); the paper's illustrated choice and the default. ``right``: the mirror image. ``shorter``: at
    the hit point, the side whose tangent turns less from the direction of travel (left on a tie).
    """

    LEFT = "left"
    RIGHT = "right"
    SHORTER = "shorter"


class RejoinRule(StrEnum):
    """Where the leader may leave the boundary again (the point V of Algorithm 4.1).

    ``segment``: only on the segment P_i P_{i+1} it was travelling, and when it comes back to U it skips
    P_{i+1} for P_{i+2} — the paper's rule, one loop round the obstacle per skipped waypoint. ``path``
    (default): also on the following segments up to the first waypoint outside the obstacle, so all the
    waypoints inside the obstacle are skipped at once, without the loops (docs/paper-notes.md).
    """

    SEGMENT = "segment"
    PATH = "path"


class FollowPlane(StrEnum):
    """The plane the leader walks the boundary in (3-D swarms; a 2-D swarm always walks horizontally).

    ``normal`` (default): the plane through P_i spanned by the segment P_i P_{i+1} and the surface normal
    at U — it contains the segment, so V is where the walk crosses it; head-on it is the horizontal
    plane. ``horizontal``: always the horizontal plane through P_i (round, never over or under).
    """

    NORMAL = "normal"
    HORIZONTAL = "horizontal"


class WalkerTopology(StrEnum):
    """What the walker's topology force may do to its boundary walk (control.obstacle_motion).

    netswarm combines the walk direction (as F_G) with the walker's topology force by eq. (5), so that
    the leader does not outrun its followers; Algorithm 4.1 itself only says "move along boundary".
    ``bounded`` (default): the topology force may slow the walk but not hold it — in a round where the
    walker's resultant along its walk falls below 5 % of its guidance term, the topology force's
    component against the walk is left out — and, in 3-D, it does not push the walker out of its
    following plane (its component across the plane is left out). ``full``: eq. (5) as is, whatever it
    does to the walk (netswarm's earlier wiring); a
    leader whose walk turns back into its own followers can be held still by their repulsion for ever
    (issue #13: a hierarchical leader at a yawed box, 0 of 20 arrived in 20,000 s).
    """

    BOUNDED = "bounded"
    FULL = "full"


class Sensing(StrEnum):
    """What a robot's obstacle sensor tells the walk (control.avoidance; docs/paper-notes.md, "Obstacles").

    ``shape`` (default, the paper's unstated assumption): once any part of an obstacle is within D, the
    robot knows its whole shape — the walker's tests (is the way to P_{i+1} blocked, is the way on from a
    candidate V clear, is a waypoint inside) query it up to the waypoint, however far beyond D.
    ``local``: what a range sensor of reach D returns — those tests see the obstacle only within D of
    the robot: the way up to D, a waypoint only if it is within D; beyond, nothing is known to be there.
    """

    SHAPE = "shape"
    LOCAL = "local"


class ObstaclesConfig(_Frozen):
    """Obstacles and the avoidance behaviour of Table IV.

    ``detection_range_m`` is D: a robot "encounters" an obstacle within D of its surface. The leader
    walks the boundary at ``standoff_m`` from the surface (default D, so U and V lie on the circle of
    radius R_obs + D of eq. (11)). ``rejoin_tolerance_m``: how close the leader's step must come to the
    path to count as reaching V. ``loop_radius_m`` (default 0.1 standoff): how close to U counts as
    coming back to U. ``follow_plane``: see :class:`FollowPlane`. ``walker_topology``: see
    :class:`WalkerTopology`; ``sensing``: see :class:`Sensing`. ``release_after_m`` and
    ``election_lease_s`` tune the temporary-leader election of leaderless swarms.
    """

    shapes: tuple[ObstacleConfig, ...] = ()
    detection_range_m: PositiveFloat = 260.0
    standoff_m: PositiveFloat | None = None
    hand_rule: HandRule = HandRule.LEFT
    rejoin: RejoinRule = RejoinRule.PATH
    rejoin_tolerance_m: PositiveFloat = 5.0
    loop_radius_m: PositiveFloat | None = None
    follow_plane: FollowPlane = FollowPlane.NORMAL
    walker_topology: WalkerTopology = WalkerTopology.BOUNDED
    sensing: Sensing = Sensing.SHAPE
    # Leaderless swarms (Algorithm 4.3): the temporary leader releases its election once it has travelled
    # release_after_m past V (it cannot see when the last robot is round); followers give up an election
    # whose leader's heartbeat has not advanced for election_lease_s (protocol.election).
    release_after_m: NonNegativeFloat = 1_000.0
    election_lease_s: PositiveFloat = 5.0
    # A robot that has just left an election starts no new one for this long (control.obstacle_motion).
    claim_holdoff_s: NonNegativeFloat = 120.0

    @model_validator(mode="after")
    def _standoff_within_detection(self) -> ObstaclesConfig:
        if self.standoff_m is not None and self.standoff_m > self.detection_range_m:
            # Beyond D the leader could not sense the wall it is supposed to keep in touch with.
            raise ValueError(f"standoff_m: must not exceed detection_range_m ({self.detection_range_m})")
        return self


def check_obstacles(obstacles: tuple[ObstacleConfig, ...], source: Vector3, swarm_extent_m: NonNegativeFloat,
                    *, destination: Vector3 | None = None, prefix: str = "obstacles.shapes") -> None:
    """Raise ``ValueError("<prefix>.K: ...")`` for the first obstacle covering the source or the destination.

    An obstacle covers the source when any part of it is closer than ``swarm_extent_m`` to it (the radius
    the swarm is deployed in, e.g. the deployment disc's radius): robots would be placed inside it.
    """
    if math.isnan(swarm_extent_m) or swarm_extent_m < 0.0:
        raise ValueError(f"swarm_extent_m: must be >= 0, got {swarm_extent_m}")
    src = np.asarray(source, dtype=float)
    for k, cfg in enumerate(obstacles):
        shape = cfg.shape()
        dist = float(shape.query(src)[0][0])
        if dist < swarm_extent_m:
            raise ValueError(f"{prefix}.{k}: covers the source (its surface is {max(dist, 0.0):.1f} m from "
                             f"path.source, inside the {swarm_extent_m:g} m the swarm is deployed in)")
        if destination is not None:
            d_dst = float(shape.query(np.asarray(destination, dtype=float))[0][0])
            if d_dst <= 0.0:
                raise ValueError(f"{prefix}.{k}: contains the destination (no robot could arrive)")
