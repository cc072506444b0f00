"""Scenario schema: one frozen, validated description of a run.

A scenario is a TOML file whose tables mirror the classes below. Defaults are the paper's Table V
(Rc = 300 m, Rd = 260 m, Vmax = 20 m/s, 10 km path, HELLO once a second); everything the paper leaves
open (thresholds Th1-Th5, strides, the repulsion constant M, timeouts) has a documented default here and
a note in ``docs/paper-notes.md``.

Invalid input never reaches the simulator: :func:`load_scenario` raises :class:`ScenarioError`, whose
message is a single line naming the field and the rule it broke, e.g.
``motion.desired_distance_m: must not exceed radio.range_m (300.0)``.
"""

from __future__ import annotations

import contextlib
import math
import tomllib
from enum import StrEnum
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, Field, SerializeAsAny, ValidationError, field_validator, model_validator

from netswarm.faults_config import (
    FailureConfig,
    FaultsConfig,
    GaussianGpsError,
    GpsErrorConfig,
    JammedRegionConfig,
    LossBurstConfig,
    NoGpsError,
    UniformGpsError,
)
from netswarm.geometry.paths import build_path
from netswarm.obstacles_config import ObstaclesConfig, check_obstacles
from netswarm.plugins import CONTROLLERS, LATENCY_MODELS, LOSS_MODELS, METRICS
from netswarm.schema import (
    Bool,
    Float,
    Int,
    NonNegativeFloat,
    PluginConfig,
    PositiveFloat,
    Probability,
    Seed,
    Vector3,
    _Frozen,
    format_validation_error,
    spelled,
)

__all__ = [
    "MIN_PERIOD_S",
    "PROFILES",
    "AdaptiveConfig",
    "AttractionLaw",
    "BernoulliLoss",
    "Channel",
    "ConstantLatency",
    "ControllerConfig",
    "DistanceLoss",
    "ExponentialLatency",
    "FailureConfig",
    "FaultsConfig",
    "GaussianGpsError",
    "GilbertElliottLoss",
    "GpsErrorConfig",
    "HopRule",
    "JammedRegionConfig",
    "LatencyConfig",
    "LeaderConfig",
    "LossBurstConfig",
    "LossConfig",
    "MetricConfig",
    "MotionConfig",
    "NeighbourEstimate",
    "NoGpsError",
    "NoLoss",
    "PaperControl",
    "PathConfig",
    "PathKind",
    "Profile",
    "RadioConfig",
    "RunConfig",
    "Scenario",
    "ScenarioError",
    "StableRule",
    "StartRule",
    "Strategy",
    "SwarmConfig",
    "UniformGpsError",
    "UniformLatency",
    "WaypointRule",
    "load_scenario",
    "parse_scenario",
]


class ScenarioError(ValueError):
    """A scenario that cannot be run; ``str()`` is one line naming the field and the rule."""


# The fastest control loop and HELLO rate a scenario may ask for (1 kHz). Faster cannot be meant for a
# radio-networked swarm moving at metres per second, and a run would take hours for seconds of travel.
MIN_PERIOD_S = 1e-3
Period = Annotated[Float, Field(ge=MIN_PERIOD_S)]


# --------------------------------------------------------------------------------------------- radio
class NoLoss(PluginConfig):
    """Every in-range packet is received."""

    kind: Literal["none"] = "none"


class BernoulliLoss(PluginConfig):
    """Each reception is lost independently with probability ``p``."""

    kind: Literal["bernoulli"] = "bernoulli"
    p: Probability


class DistanceLoss(PluginConfig):
    """Loss grows with distance: ``p_loss(d) = loss_at_range * (d / Rc) ** exponent``."""

    kind: Literal["distance"] = "distance"
    exponent: PositiveFloat = 4.0
    loss_at_range: Probability = 0.5


class GilbertElliottLoss(PluginConfig):
    """Bursty loss: a two-state Markov chain per directed link, stepped once per packet on that link."""

    kind: Literal["gilbert_elliott"] = "gilbert_elliott"
    p_good_to_bad: Probability = 0.05
    p_bad_to_good: Probability = 0.3
    loss_good: Probability = 0.0
    loss_bad: Probability = 1.0

    @property
    def stationary_bad(self) -> float:
        """pi_b = p_gb / (p_gb + p_bg): the long-run share of packets sent in the bad state."""
        denom = self.p_good_to_bad + self.p_bad_to_good
        return self.p_good_to_bad / denom if denom > 0 else 0.0

    @property
    def stationary_loss(self) -> float:
        """The long-run loss rate, pi_g * loss_good + pi_b * loss_bad."""
        pb = self.stationary_bad
        return (1.0 - pb) * self.loss_good + pb * self.loss_bad


def _loss_model(value: Any) -> PluginConfig:
    return LOSS_MODELS.validate(value)


def _latency_model(value: Any) -> PluginConfig:
    return LATENCY_MODELS.validate(value)


# A loss (latency) table is validated by the config model its ``kind`` names in the registry, built-in or
# a plug-in's (netswarm.plugins), and dumped with that model's own fields (SerializeAsAny), so run keys and
# logged scenarios carry every parameter.
LossConfig = Annotated[SerializeAsAny[PluginConfig], BeforeValidator(_loss_model)]


class ConstantLatency(PluginConfig):
    kind: Literal["constant"] = "constant"
    delay_s: NonNegativeFloat = 0.0


class UniformLatency(PluginConfig):
    kind: Literal["uniform"] = "uniform"
    low_s: NonNegativeFloat
    high_s: NonNegativeFloat

    @model_validator(mode="after")
    def _ordered(self) -> UniformLatency:
        if self.high_s < self.low_s:
            raise ValueError(f"high_s: must be >= low_s ({self.low_s})")
        return self


class ExponentialLatency(PluginConfig):
    """A fixed base delay plus an exponentially distributed queueing delay."""

    kind: Literal["exponential"] = "exponential"
    base_s: NonNegativeFloat = 0.0
    mean_s: PositiveFloat


LatencyConfig = Annotated[SerializeAsAny[PluginConfig], BeforeValidator(_latency_model)]


class PaperControl(PluginConfig):
    """The paper's motion strategy: Table II (leaderless), Table III (followers), Table IV (obstacles),
    as ``leader`` and ``obstacles`` configure them."""

    kind: Literal["paper"] = "paper"


def _controller(value: Any) -> PluginConfig:
    return CONTROLLERS.validate(value)


def _metric(value: Any) -> PluginConfig:
    return METRICS.validate(value)


# ``motion.controller`` names the motion strategy (a plug-in's, or the paper's); ``run.metrics`` extra
# metrics computed beside the built-in ones (netswarm.plugins).
ControllerConfig = Annotated[SerializeAsAny[PluginConfig], BeforeValidator(_controller)]
MetricConfig = Annotated[SerializeAsAny[PluginConfig], BeforeValidator(_metric)]


class Channel(StrEnum):
    """What a robot's neighbour table is filled from (docs/paper-notes.md, "Ideal information").

    ``hello``: netswarm's subject — asynchronous HELLOs every ``hello_period_s`` with jitter, through the
    loss and latency chain, entries expiring after ``neighbour_timeout_s``. ``ideal``: the paper's own
    assumption — every robot knows its in-range neighbours' current state at every control round. It is
    realised with the same machinery: every robot sends a HELLO a microsecond before each control round
    (period = ``motion.control_period_s``, no jitter, no loss, no latency) and an entry lapses at the
    first round that does not refresh it. The HELLO timing fields are then not used.
    """

    HELLO = "hello"
    IDEAL = "ideal"


class RadioConfig(_Frozen):
    """The shared medium and the HELLO protocol (paper §II, §IV-A: one HELLO a second)."""

    channel: Channel = Channel.HELLO
    range_m: PositiveFloat = 300.0
    hello_period_s: Period = 1.0
    hello_jitter_s: NonNegativeFloat = 0.05
    neighbour_timeout_s: PositiveFloat = 3.5
    loss: tuple[LossConfig, ...] = ()
    latency: LatencyConfig = ConstantLatency()

    @model_validator(mode="after")
    def _jitter_below_period(self) -> RadioConfig:
        if self.hello_jitter_s >= self.hello_period_s:
            raise ValueError(f"hello_jitter_s: must be < hello_period_s ({self.hello_period_s})")
        if self.channel is Channel.IDEAL:
            if self.loss:
                raise ValueError("loss: must be empty when channel = 'ideal' (it loses nothing)")
            if self.latency != ConstantLatency():
                raise ValueError("latency: must be zero when channel = 'ideal'")
        return self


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
    to a stop two hops deeper. ``"stretch"`` paces the leader by the longest link in the hierarchy
    behind it — each robot's distance to its nearest neighbour with a lower index, the longest of them
    flowing back to the leader in the HELLOs like the tails: full guidance below
    ``stretch_slow_fraction`` of radio.range_m, none from ``stretch_stop_fraction`` on, linear between,
    and none with an empty table; ``"depth_stretch"`` paces it by both, their shares multiplied.
    ``lost_follower = "heading"``: a follower that has lost the
    hierarchy (no hop index, or no neighbour that may attract it) keeps moving along its last heading,
    as a guidance force fading with time constant ``lost_heading_s`` (``"stop"``, the paper: it feels
    its neighbours' repulsion only and stands still). ``rear_attraction`` (hierarchical followers): the
    weight of the attraction from the neighbours eq. (7) leaves out — equal or higher hop index, the
    robots behind — 0 in the paper.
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
    lost_follower: Literal["stop", "heading"] = "stop"
    lost_heading_s: PositiveFloat = 30.0
    rear_attraction: Annotated[Float, Field(ge=0.0, le=1.0)] = 0.0

    @model_validator(mode="after")
    def _stretch_band(self) -> LeaderConfig:
        if self.stretch_stop_fraction <= self.stretch_slow_fraction:
            raise ValueError(f"stretch_stop_fraction: must be > stretch_slow_fraction "
                             f"({self.stretch_slow_fraction})")
        return self


class StartRule(StrEnum):
    """How initialisation ends and travel starts (docs/paper-notes.md, "Travel start").

    ``flood`` (default): the robots decide, from their own tables (``protocol.start``): readiness spreads
    hop by hop in the HELLOs, and the first robot to see its whole neighbourhood ready orders a start
    time that floods back. ``oracle``: the simulator starts everyone at once when the *true* Rc-graph is
    biconnected and every robot has settled — the paper's assumption, kept for reproducing its figures.
    """

    FLOOD = "flood"
    ORACLE = "oracle"


class RunConfig(_Frozen):
    """Run length and initialisation. ``init_repair``: during initialisation a robot with a single
    neighbour in its table closes in to ``init_repair_fraction`` Rd of it, to pick up a second one
    (docs/paper-notes.md, "Initialisation"); off in the ``original`` profile.

    ``init_max_s`` is the mission's deadline for initialisation: every robot holds it (GPS gives them a
    common clock) and starts at it whatever it has heard. ``start_delay_s``: how far ahead of its order a
    ``flood`` start is set, so that the order reaches the whole swarm before anyone moves off;
    ``start_hops``: the readiness count that lets a robot order the start (default N - 1, the most hops any
    robot of a connected swarm can be from another).
    """

    max_time_s: PositiveFloat = 3_600.0
    init_max_s: NonNegativeFloat = 120.0
    init_min_s: NonNegativeFloat = 3.0
    init_repair: Bool = True
    init_repair_fraction: Annotated[Float, Field(gt=0.0, lt=1.0)] = 0.5
    start: StartRule = StartRule.FLOOD
    start_delay_s: NonNegativeFloat = 5.0
    start_hops: Annotated[Int, Field(ge=1, le=1_000_000)] | None = None
    metrics: tuple[MetricConfig, ...] = ()

    @model_validator(mode="after")
    def _init_window(self) -> RunConfig:
        if self.init_min_s > self.init_max_s:
            raise ValueError(f"init_min_s: must not exceed init_max_s ({self.init_max_s})")
        return self


class Profile(StrEnum):
    """A named set of readings of the paper (docs/paper-notes.md, "Profiles").

    ``fidelity`` (default): the readings that reproduce the paper's own timing under ideal information.
    ``original``: netswarm's first readings, with which every result before the paper-fidelity work was
    made; a scenario naming it runs as those did. Fields a scenario sets itself win over its profile.
    """

    FIDELITY = "fidelity"
    ORIGINAL = "original"


# The fields each profile sets (dotted keys). The field declarations' defaults are the fidelity values.
PROFILES: dict[Profile, dict[str, Any]] = {
    Profile.FIDELITY: {
        "motion.stop_slack": "all",
        "adaptive.ratio_max": 3.0,
        "adaptive.stable_rule": "desired",
        "run.init_repair": True,
    },
    Profile.ORIGINAL: {
        "motion.stop_slack": "followers",
        "adaptive.ratio_max": 1.5,
        "adaptive.stable_rule": "range",
        "run.init_repair": False,
    },
}


def _apply_profile(data: dict[str, Any], profile: Profile, *, force: bool) -> dict[str, Any]:
    """``data`` with ``profile``'s fields filled in: only where unset, or (``force``) everywhere."""
    out = dict(data)
    for dotted, value in PROFILES[profile].items():
        table, key = dotted.split(".")
        node = out.get(table, {})
        if not isinstance(node, dict):
            continue  # a model instance: set explicitly by the caller
        if force or key not in node:
            out[table] = {**node, key: value}
    return out


class Scenario(_Frozen):
    """A complete run description. Frozen: a run can never change its own inputs."""

    # Names become file names (``<name>-seed<seed>.json``): no path separators, no leading dot.
    name: Annotated[str, Field(pattern=r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$", max_length=120)] = "unnamed"
    description: str = ""
    seed: Seed = 0
    profile: Profile = Profile.FIDELITY
    swarm: SwarmConfig = SwarmConfig()
    path: PathConfig = PathConfig()
    radio: RadioConfig = RadioConfig()
    motion: MotionConfig = MotionConfig()
    adaptive: AdaptiveConfig = AdaptiveConfig()
    leader: LeaderConfig = LeaderConfig()
    faults: FaultsConfig = FaultsConfig()
    obstacles: ObstaclesConfig = ObstaclesConfig()
    run: RunConfig = RunConfig()

    def deployment_spacing_m(self) -> float:
        """Mean spacing of the initial swarm: ``swarm.deploy_spacing_m``, else Rd on the lattice and
        0.8 Rd for a random deployment (docs/paper-notes.md, "Initialisation")."""
        sw = self.swarm
        rd = self.motion.desired_distance_m
        return sw.deploy_spacing_m or (rd if sw.deployment == "lattice" else 0.8 * rd)

    def deployment_radius_m(self) -> float:
        """Radius around ``path.source`` the initial swarm occupies, with one spacing to spare."""
        from netswarm.world.deployment import deployment_radius_m  # imports networkx: only when asked

        spacing = self.deployment_spacing_m()
        # Lattice points fill the same density; one spacing more covers the outermost ring.
        return deployment_radius_m(self.swarm.n_robots, self.swarm.dimensions, spacing) + spacing

    @model_validator(mode="before")
    @classmethod
    def _profile_defaults(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        try:
            profile = Profile(data.get("profile", Profile.FIDELITY))
        except ValueError:
            return data  # the field's own validation names the bad value
        return _apply_profile(data, profile, force=False)

    @model_validator(mode="after")
    def _cross_fields(self) -> Scenario:
        if self.motion.desired_distance_m > self.radio.range_m:
            raise ValueError(
                f"motion.desired_distance_m: must not exceed radio.range_m ({self.radio.range_m})"
            )
        if self.motion.control_period_s > self.run.max_time_s:
            raise ValueError(
                f"motion.control_period_s: must not exceed run.max_time_s ({self.run.max_time_s})")
        n = self.swarm.n_robots
        # A random failure never takes the leader: with one, N - 1 robots can fail.
        can_fail = n - (0 if self.leader.strategy is Strategy.LEADERLESS else 1)
        listed: set[int] = set()
        drawn = 0
        for k, failure in enumerate(self.faults.failures):
            bad = [r for r in failure.robots if r >= n]
            if bad:
                raise ValueError(f"faults.failures.{k}.robots: ids must be < swarm.n_robots ({n}), got {bad}")
            listed.update(failure.robots)
            drawn += failure.count
            if failure.count and len(listed) + drawn > can_fail:
                raise ValueError(f"faults.failures.{k}.count: the failures up to here take "
                                 f"{len(listed) + drawn} robots, more than the {can_fail} that can fail "
                                 f"(swarm.n_robots = {n}{', less the leader' if can_fail < n else ''})")
        if self.obstacles.shapes:
            check_obstacles(self.obstacles.shapes, self.path.source, self.deployment_radius_m(),
                            destination=tuple(build_path(self.path).destination))
        spacing = self.swarm.deploy_spacing_m
        if spacing is not None and spacing > self.radio.range_m:
            # Robots further apart than Rc on average cannot form the biconnected network travel starts from.
            raise ValueError(f"swarm.deploy_spacing_m: must not exceed radio.range_m ({self.radio.range_m})")
        kind = self.motion.controller.kind
        if kind != "paper":
            # Tables III and IV are the paper's controller's: never swap a user's controller for them.
            if self.leader.strategy is not Strategy.LEADERLESS:
                raise ValueError(f"motion.controller: kind {kind!r} steers a leaderless swarm; the "
                                 f"{self.leader.strategy} strategy's followers are the paper's "
                                 "(kind 'paper')")
            if self.obstacles.shapes:
                raise ValueError(f"motion.controller: kind {kind!r} cannot bypass obstacles (Table IV drives "
                                 "the paper's controller); remove obstacles.shapes or use kind 'paper'")
        kinds = [m.kind for m in self.run.metrics]
        if len(set(kinds)) < len(kinds):
            raise ValueError("run.metrics: each metric kind at most once (their values share one namespace)")
        if self.leader.leader_id is not None and self.leader.leader_id >= self.swarm.n_robots:
            raise ValueError(
                f"leader.leader_id: must be < swarm.n_robots ({self.swarm.n_robots})")
        if self.swarm.dimensions == 2:
            z = [self.path.source[2], self.path.direction[2], *(w[2] for w in self.path.waypoints)]
            if any(v != 0.0 for v in z):
                raise ValueError("path: swarm.dimensions = 2 needs every z coordinate to be 0")
        return self

    def with_overrides(self, overrides: dict[str, Any]) -> Scenario:
        """A new scenario with dotted-key overrides applied (``{"radio.range_m": 350}``), re-validated."""
        data = self.model_dump(mode="json")
        if "profile" in overrides:
            # A new profile brings its own readings, except those the overrides name themselves.
            with contextlib.suppress(ValueError):  # validation below reports a bad profile name
                data = _apply_profile(data, Profile(overrides["profile"]), force=True)
        for dotted, value in overrides.items():
            node = data
            *parents, leaf = dotted.split(".")
            for key in parents:
                if not isinstance(node.get(key), dict):
                    raise ScenarioError(f"{dotted}: no such field")
                node = node[key]
            node[leaf] = value
        return parse_scenario(data)


def parse_scenario(data: dict[str, Any]) -> Scenario:
    """Validate a plain mapping into a :class:`Scenario`, raising a one-line :class:`ScenarioError`."""
    try:
        return Scenario.model_validate(data)
    except ValidationError as err:
        raise ScenarioError(format_validation_error(err)) from None


def read_toml(path: str | Path, what: str) -> dict[str, Any]:
    """The table in TOML file ``path`` (a ``what``: "scenario", "sweep file"), or a one-line
    :class:`ScenarioError` naming the file: unreadable, not UTF-8, or malformed."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as err:
        raise ScenarioError(f"{p}: cannot read {what} ({err.strerror})") from None
    except UnicodeDecodeError:
        raise ScenarioError(f"{p}: not a UTF-8 text file") from None
    if text.startswith("\ufeff"):
        # TOML has no byte-order mark; tomllib would only say "Invalid statement (line 1, column 1)".
        raise ScenarioError(f"{p}: starts with a UTF-8 byte-order mark (BOM); save it as UTF-8 without one")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ScenarioError(f"{p}: malformed TOML ({err})") from None


def load_scenario(path: str | Path) -> Scenario:
    """Read and validate a TOML scenario file; an empty (or comment-only) file is refused, not run as
    every default under the name "unnamed"."""
    data = read_toml(path, "scenario")
    if not data:
        raise ScenarioError(f"{path}: empty scenario (no keys or tables; every field has a default, "
                            "but a run is named and described by its file)")
    return parse_scenario(data)
