"""Scenario schema: one frozen, validated description of a run.

A scenario is a TOML file whose tables mirror the classes below. Defaults are the paper's Table V
(Rc = 300 m, Rd = 260 m, Vmax = 20 m/s, 10 km path, HELLO once a second); everything the paper leaves
open (thresholds Th1-Th5, strides, the repulsion constant M, timeouts) has a documented default here and
a note in ``docs/paper-notes.md``.

Invalid input never reaches the simulator: :func:`load_scenario` raises :class:`ScenarioError`, whose
message is a single line naming the field and the rule it broke, e.g.
``motion.desired_distance_m: must not exceed radio.range_m (300.0)``.

The package has one module per table (``radio``, ``motion`` for path/motion/adaptive/swarm, ``leader``,
``run``, ``faults``, ``obstacles``), the whole ``scenario`` with its cross-table rules, and ``loading``,
the TOML boundary; every public name is re-exported here. The frozen, strict base and the unit types
(:mod:`netswarm.schema`) stay outside the package: plug-ins subclass them without importing the schema.
"""

from __future__ import annotations

from netswarm.config.base import (
    MIN_PERIOD_S,
    Period,
    ScenarioError,
)
from netswarm.config.faults import (
    FailureConfig,
    FaultsConfig,
    GaussianGpsError,
    GpsErrorConfig,
    JammedRegionConfig,
    LossBurstConfig,
    NoGpsError,
    UniformGpsError,
)
from netswarm.config.leader import (
    HopRule,
    LeaderConfig,
    Strategy,
)
from netswarm.config.loading import (
    load_scenario,
    read_toml,
)
from netswarm.config.motion import (
    AdaptiveConfig,
    AttractionLaw,
    ControllerConfig,
    MotionConfig,
    NeighbourEstimate,
    PaperControl,
    PathConfig,
    PathKind,
    StableRule,
    SwarmConfig,
    WaypointRule,
)
from netswarm.config.radio import (
    BernoulliLoss,
    CarrierSenseConfig,
    Channel,
    ConstantLatency,
    DistanceLoss,
    ExponentialLatency,
    GilbertElliottLoss,
    LatencyConfig,
    LossConfig,
    NoLoss,
    PhyConfig,
    ProtocolPhy,
    RadioConfig,
    RangePhy,
    SinrPhy,
    UniformLatency,
)
from netswarm.config.run import (
    MetricConfig,
    RunConfig,
    StartRule,
)
from netswarm.config.scenario import (
    PROFILES,
    Profile,
    Scenario,
    parse_scenario,
)

__all__ = [
    "MIN_PERIOD_S",
    "PROFILES",
    "AdaptiveConfig",
    "AttractionLaw",
    "BernoulliLoss",
    "CarrierSenseConfig",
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
    "Period",
    "PhyConfig",
    "Profile",
    "ProtocolPhy",
    "RadioConfig",
    "RangePhy",
    "RunConfig",
    "Scenario",
    "ScenarioError",
    "SinrPhy",
    "StableRule",
    "StartRule",
    "Strategy",
    "SwarmConfig",
    "UniformGpsError",
    "UniformLatency",
    "WaypointRule",
    "load_scenario",
    "parse_scenario",
    "read_toml",
]
