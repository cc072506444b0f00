"""The ``[path]``, ``[motion]``, ``[adaptive]`` and ``[swarm]`` tables: the preplanned path P (§II), the
forces and kinematics of eqs. (1)-(6), the motion strategy (``motion.controller``), Table II's
self-adaptive ratio rules and the swarm's size and deployment.
"""

from __future__ import annotations

import math
from enum import StrEnum
from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, Field, SerializeAsAny, field_validator, model_validator

from netswarm.config.base import Period
from netswarm.plugins import CONTROLLERS
from netswarm.schema import (
    Bool,
    Float,
    Int,
    NonNegativeFloat,
    PluginConfig,
    PositiveFloat,
    Vector3,
    _Frozen,
    spelled,
)


# --------------------------------------------------------------------------------------------- path
class PathKind(StrEnum):
    LINE = "line"
    SINE = "sine"
    CIRCLE = "circle"
    POLYLINE = "polyline"


class PathConfig(_Frozen):
    """The preplanned path P = <P_1 ... P_K> (paper §II).

    ``line``, ``sine`` (one cycle, ``amplitude_m``) and ``circle`` have total length ``length_m`` and
    start at ``source``; ``direction`` orients the line and the sine's axis. ``polyline`` uses
    ``waypoints`` as given. Generated paths are sampled every ``waypoint_spacing_m``. A ``circle`` is
    an arc of ``arc_deg`` degrees and arc length ``length_m``: by default the half circle from S to the
    diametrically opposite T; 360 is the full circle back to S (docs/paper-notes.md, "Path kinds").
    """

    kind: PathKind = PathKind.LINE
    length_m: PositiveFloat = 10_000.0
    amplitude_m: NonNegativeFloat = 1_500.0
    source: Vector3 = (0.0, 0.0, 0.0)
    direction: Vector3 = (1.0, 0.0, 0.0)
    waypoints: tuple[Vector3, ...] = ()
    waypoint_spacing_m: PositiveFloat = 200.0
    arc_deg: Annotated[Float, Field(gt=0.0, le=360.0)] = 180.0

    @model_validator(mode="after")
    def _shape(self) -> PathConfig:
        if self.kind is PathKind.POLYLINE:
            if len(self.waypoints) < 2:
                raise ValueError(f"waypoints: a polyline needs at least 2 points, got {len(self.waypoints)}")
            for a, b in zip(self.waypoints, self.waypoints[1:], strict=False):
                if math.dist(a, b) == 0.0:
                    raise ValueError("waypoints: consecutive points must differ")
        elif self.waypoints:
            raise ValueError(f"waypoints: only allowed when kind = 'polyline' (kind is '{self.kind}')")
        if self.kind is PathKind.SINE and self.length_m <= 4.0 * self.amplitude_m:
            # One sine cycle of amplitude A is always longer than 4A: no wavelength fits.
            raise ValueError(f"amplitude_m: one sine cycle needs length_m > 4 * amplitude_m "
                             f"({4.0 * self.amplitude_m})")
        if math.hypot(*self.direction) == 0.0:
            raise ValueError("direction: must be a non-zero vector")
        return self


# --------------------------------------------------------------------------------------------- motion
class PaperControl(PluginConfig):
    """The paper's motion strategy: Table II (leaderless), Table III (followers), Table IV (obstacles),
    as ``leader`` and ``obstacles`` configure them."""

    kind: Literal["paper"] = "paper"


# ``motion.controller`` names the motion strategy (a plug-in's, or the paper's), validated by the model
# its kind names in the controller registry (netswarm.plugins).
def _controller(value: Any) -> PluginConfig:
    return CONTROLLERS.validate(value)



ControllerConfig = Annotated[SerializeAsAny[PluginConfig], BeforeValidator(_controller)]


class AttractionLaw(StrEnum):
    """Magnitude of the attractive force f_A(i, j) for Rd < D <= Rc.

    ``paper`` is eq. (2) literally, |f_A| = D, which jumps from 0 to Rd at D = Rd; ``spring`` is
    |f_A| = Rd (D - Rd) / (Rc - Rd): zero at Rd, equal to the paper's Rd at Rc (docs/paper-notes.md).
    """

    PAPER = "paper"
    SPRING = "spring"


class WaypointRule(StrEnum):
    """When a robot has "visited" P_{i+1} and turns to P_{i+2}.

    ``radius``: within ``waypoint_radius_m`` of it (the literal reading). ``passed``: that, or it has
    crossed the plane through P_{i+1} perpendicular to the segment P_i P_{i+1}.
    """

    RADIUS = "radius"
    PASSED = "passed"


class NeighbourEstimate(StrEnum):
    """Where a controller places a neighbour it heard ``age`` seconds ago (docs/message-loss.md,
    "Staleness").

    ``last_heard`` (default, the paper's Table II: "add j to N(i) with its position"): at the position its
    last HELLO advertised. ``dead_reckoning``: at that position plus the velocity the HELLO also carried
    times the entry's age, as vehicular beaconing does — beyond the paper.
    """

    LAST_HEARD = "last_heard"
    DEAD_RECKONING = "dead_reckoning"


class MotionConfig(_Frozen):
    """Forces and kinematics, eqs. (1)-(6); ``neighbour_estimate``: see :class:`NeighbourEstimate`."""

    desired_distance_m: PositiveFloat = 260.0
    v_max_mps: PositiveFloat = 20.0
    control_period_s: Period = 0.5
    repulsion_m3: PositiveFloat = 2.0e7
    attraction: AttractionLaw = AttractionLaw.SPRING
    spring_gain: PositiveFloat | None = None
    force_scale_m: PositiveFloat = 40.0
    guidance_cap_m: PositiveFloat | None = 100.0
    lateral_gain: Annotated[Float, Field(ge=0.0, le=1.0)] = 0.05
    waypoint_rule: WaypointRule = WaypointRule.PASSED
    waypoint_radius_m: PositiveFloat = 60.0
    arrival_radius_m: PositiveFloat = 30.0
    stop_distance_m: PositiveFloat | None = None
    stop_slack: Literal["all", "followers"] = "all"
    neighbour_estimate: NeighbourEstimate = NeighbourEstimate.LAST_HEARD
    controller: ControllerConfig = PaperControl()


class StableRule(StrEnum):
    """Table II's third condition, "topology is stable and neighbors are strongly connected" (garbled in
    print as ``SD(i) <= Th_1 and R_1 - Avr(i) > Th_1``; docs/paper-notes.md). Both read SD(i) <= Th3.

    ``desired``: |Avr(i) - Rd| <= Th4 — "reliably maintaining the desired distance", the prose's words.
    ``range``: Rc - Avr(i) > Th4 — well inside the radio range (netswarm's first reading).
    """

    DESIRED = "desired"
    RANGE = "range"


class AdaptiveConfig(_Frozen):
    """The self-adaptive mechanism of Table II (ratios alpha_A/alpha_R and beta_G/beta_T)."""

    enabled: Bool = True
    stable_rule: StableRule = StableRule.DESIRED
    th1_m: NonNegativeFloat = 10.0
    th2_m: NonNegativeFloat = 10.0
    th3_m: NonNegativeFloat = 15.0
    th4_m: NonNegativeFloat = 30.0
    th5_m: NonNegativeFloat = 30.0
    delta1: PositiveFloat = 0.02
    delta2: PositiveFloat = 0.02
    initial_alpha_ratio: PositiveFloat = 1.0
    initial_beta_ratio: PositiveFloat = 1.0
    ratio_min: PositiveFloat = 0.5
    ratio_max: PositiveFloat = 3.0

    @model_validator(mode="after")
    def _bounds(self) -> AdaptiveConfig:
        if self.ratio_max < self.ratio_min:
            raise ValueError(f"ratio_max: must be >= ratio_min ({self.ratio_min})")
        for name in ("initial_alpha_ratio", "initial_beta_ratio"):
            v = getattr(self, name)
            if not self.ratio_min <= v <= self.ratio_max:
                raise ValueError(
                    f"{name}: must lie in [ratio_min, ratio_max] = [{self.ratio_min}, {self.ratio_max}]")
        return self


class SwarmConfig(_Frozen):
    """How many robots, in how many dimensions, deployed how (paper §IV-B: randomly around S).

    ``lattice`` places robots on a triangular (2-D) or face-centred cubic (3-D) lattice at
    ``deploy_spacing_m`` (default Rd) around S: biconnected at every N while the spacing is at most Rc,
    and at rest, for large-swarm experiments.
    """

    n_robots: Annotated[Int, Field(ge=1)] = 20
    dimensions: Literal[2, 3] = 2
    deployment: Literal["random", "lattice"] = "random"
    deploy_spacing_m: PositiveFloat | None = None

    @field_validator("dimensions", mode="before")
    @classmethod
    def _integer_dimensions(cls, value: Any) -> Any:
        if not isinstance(value, int) or isinstance(value, bool):
            raise ValueError(f"must be the integer 2 or 3, not {spelled(value)}")
        return value
