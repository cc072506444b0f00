"""Building a run: a scenario and a seed in, the components of :class:`netswarm.sim.SwarmRun` out.

Each function builds one concept from its scenario table, through the registries where the scenario
names a kind (``netswarm.plugins``), drawing only from its own named random stream (``netswarm.rng``), so
building is pure: the same scenario and seed build the same components, and switching one part on never
shifts another's draws. Nothing here runs anything; :mod:`netswarm.sim` wires the parts into SimPy
processes and steps them.

* :func:`deploy_swarm` — the initial positions around S (§IV-A: random, biconnected; or a lattice);
* :func:`neighbour_tables` — every robot's table (what it heard, expiring);
* :func:`build_medium` — the shared medium with its loss chain and latency model (ns-3's chained loss
  models, a separate delay model), delivering into the neighbour tables;
* :func:`build_roles` — who leads and how everyone moves (§III-A Table II, §III-B Table III and the hop
  indices, §III-C Table IV), as :class:`Roles`;
* :func:`build_start` — the distributed travel start (``run.start = "flood"``), or None for the oracle;
* :func:`hello_timing` — every robot's HELLO period, jitter and first phase;
* :func:`build_hello_fields` and :func:`build_extra_metrics` — the plug-in HELLO fields
  (``radio.hello_fields``) and extra metrics (``run.metrics``) the scenario names.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import simpy
from numpy.typing import NDArray

from netswarm.config import (
    Channel,
    ProtocolPhy,
    RangePhy,
    Scenario,
    ScenarioError,
    SinrPhy,
    StartRule,
    Strategy,
)
from netswarm.control.contract import Controller, ControllerContext
from netswarm.control.follower import FollowerController, RoleController
from netswarm.control.motion import SETTLED_FRACTION
from netswarm.control.obstacle_motion import ObstacleMotion
from netswarm.geometry.obstacles import obstacles_from_config
from netswarm.geometry.paths import Path
from netswarm.metrics.extra import MetricConsumer, MetricContext
from netswarm.plugins import CONTROLLERS, HELLO_FIELDS, METRICS
from netswarm.protocol.election import ElectionState
from netswarm.protocol.hello_fields import AdvertisedValues, HelloFieldContext
from netswarm.protocol.hierarchy import HopIndexProtocol, choose_leader
from netswarm.protocol.neighbours import NeighbourTables
from netswarm.protocol.roster import Roster
from netswarm.protocol.start import StartProtocol
from netswarm.radio.csma import CarrierSense
from netswarm.radio.delay import build_delay_model
from netswarm.radio.jamming import JammedRegions
from netswarm.radio.loss import LossChain, WindowedLossModel, build_loss_chain
from netswarm.radio.medium import Medium
from netswarm.radio.packets import NO_HOP, Role
from netswarm.radio.phy import LinkBudget
from netswarm.radio.shadowing import Shadowing
from netswarm.rng import Streams
from netswarm.world.deployment import deploy, deploy_lattice
from netswarm.world.faults import clock_periods

__all__ = ["IDEAL_LEAD_S", "SETTLED_FRACTION", "HelloTiming", "Roles", "build_extra_metrics",
           "build_hello_fields", "build_medium", "build_roles", "build_start", "deploy_swarm", "hello_timing",
           "neighbour_tables"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

# Ideal information (``radio.channel = "ideal"``): every HELLO goes out this long before a control round,
# so what a table holds at the round is the neighbours' state of a microsecond ago.
IDEAL_LEAD_S = 1e-6


def deploy_swarm(sc: Scenario, path: Path, streams: Streams) -> FloatArray:
    """The robots' initial true positions around S; a random deployment that finds no biconnected draw
    is the scenario's fault (a one-line :class:`ScenarioError`), not the simulator's."""
    n, dims = sc.swarm.n_robots, sc.swarm.dimensions
    if sc.swarm.deployment == "lattice":
        return deploy_lattice(n, dims=dims, source=path.source, spacing_m=sc.deployment_spacing_m())
    try:
        return deploy(n, dims=dims, source=path.source, spacing_m=sc.deployment_spacing_m(),
                      range_m=sc.radio.range_m, rng=streams.generator("deployment"))
    except RuntimeError as err:
        raise ScenarioError(str(err)) from None


def neighbour_tables(sc: Scenario) -> NeighbourTables:
    """Every robot's table; under ideal information an entry lapses at the first round not refreshing it."""
    ideal = sc.radio.channel is Channel.IDEAL
    return NeighbourTables(sc.swarm.n_robots,
                           sc.motion.control_period_s if ideal else sc.radio.neighbour_timeout_s)


def build_medium(env: simpy.Environment, sc: Scenario, streams: Streams, tables: NeighbourTables,
                 travel_clock_s: Callable[[], float]) -> Medium:
    """The medium: range at send time, the loss chain (``radio.loss``, then the faults' loss bursts),
    the latency model, jammed regions; arrivals go into ``tables``. Faults are timed on the travel clock."""
    n, rc = sc.swarm.n_robots, sc.radio.range_m
    rngs = {f"radio.loss.{i}": streams.generator(f"radio.loss.{i}") for i in range(len(sc.radio.loss))}
    # Loss models that change in time read the simulated clock (LossContext.clock).
    loss = build_loss_chain(sc.radio.loss, n_robots=n, range_m=rc, rng_for=rngs, clock=lambda: float(env.now))
    faults = sc.faults
    if faults.loss_bursts:
        loss = LossChain([*loss.models, WindowedLossModel(
            [(b.start_s, b.end_s, b.p) for b in faults.loss_bursts], travel_clock_s,
            streams.generator("faults.loss_bursts"))])
    phy = sc.radio.phy
    airtime = phy.airtime_s if isinstance(phy, ProtocolPhy | SinrPhy) else 0.0
    budget = None
    if isinstance(phy, SinrPhy):
        shadowing = Shadowing.from_seed_sequence(
            phy.shadowing_sigma_db, phy.shadowing_coherence_s,
            streams.sequence("radio.shadowing")) if phy.shadowing_sigma_db > 0.0 else None
        budget = LinkBudget(phy.tx_power_dbm, phy.noise_floor_dbm, phy.sinr_threshold_db,
                            phy.path_loss_exponent, phy.reference_loss_db, shadowing)
    return Medium(
        env, range_m=rc, max_speed_mps=sc.motion.v_max_mps, period_s=sc.motion.control_period_s, loss=loss,
        delay=build_delay_model(sc.radio.latency, streams.generator("radio.latency")),
        deliver=tables.receive, deliver_rows=tables.receive_rows,
        jam=JammedRegions(faults.jammed, dims=sc.swarm.dimensions, clock=travel_clock_s),
        airtime_s=airtime, capture_db=phy.capture_db if isinstance(phy, ProtocolPhy) else None,
        path_loss_exponent=phy.path_loss_exponent if isinstance(phy, ProtocolPhy) else 3.0, budget=budget,
        csma=_carrier_sense(phy, streams))


def _carrier_sense(phy: RangePhy | ProtocolPhy | SinrPhy, streams: Streams) -> CarrierSense | None:
    """Listen-before-send, when the physical layer asks for it; its back-offs from ``radio.csma``."""
    if not isinstance(phy, ProtocolPhy | SinrPhy) or phy.carrier_sense is None:
        return None
    cs = phy.carrier_sense
    return CarrierSense(airtime_s=phy.airtime_s, sense_delay_s=cs.sense_delay_s,
                        backoff_mean_s=cs.backoff_mean_s,
                        max_attempts=cs.max_attempts if cs.max_attempts is not None else 2**62,
                        rng=streams.generator("radio.csma"))


@dataclass
class Roles:
    """Who leads and how everyone moves. The arrays are per robot and each has one owner that writes it:
    ``hop`` and ``leader_seq`` belong to the hierarchy (the leader case) or to the election (a leaderless
    swarm at an obstacle), ``role`` and the claims to the run's protocol stage; everyone else reads."""

    controller: Controller
    leader: int  # the fixed leader (-1: none)
    hierarchy: HopIndexProtocol | None
    avoid: ObstacleMotion | None
    election: ElectionState | None
    role: IntArray
    hop: IntArray
    leader_seq: IntArray
    claim_leader: IntArray
    claim_epoch: IntArray
    roster: Roster | None = None  # leader.rejoin = "roster" (the leader case only)


def build_roles(sc: Scenario, path: Path, positions: FloatArray) -> Roles:
    """The motion strategy and its protocols: the scenario's controller for a leaderless swarm (the
    paper's Table II by default, or a plug-in's), a leader with hop indices and Table III followers
    (§III-B), and Table IV's obstacle motion with temporary-leader elections (§III-C)."""
    n = sc.swarm.n_robots
    role = np.full(n, int(Role.LEADERLESS), dtype=np.int64)
    hop = np.full(n, NO_HOP, dtype=np.int64)
    leader_seq = np.full(n, -1, dtype=np.int64)
    leader = -1
    hierarchy: HopIndexProtocol | None = None
    roster: Roster | None = None
    lc = sc.leader
    controller: Controller
    if lc.strategy is Strategy.LEADERLESS:
        ctl = sc.motion.controller
        controller = CONTROLLERS.plugin_of(ctl, "motion.controller").build(ctl, ControllerContext(sc, path))
    else:
        # §III-B: one leader knows P; hop indices travel in the HELLOs (protocol.hierarchy).
        leader = choose_leader(positions, path.waypoints, leader_id=lc.leader_id, choice=lc.choice)
        hierarchy = HopIndexProtocol(
            n, leader, lc.hop_rule, control_period_s=sc.motion.control_period_s,
            timeout_s=lc.leader_timeout_s, window_s=lc.epoch_window_s,
            max_index=lc.max_hop_index if lc.max_hop_index is not None else max(1, n - 1),
            range_m=sc.radio.range_m)
        hop, leader_seq = hierarchy.hop, hierarchy.epoch
        role[:] = int(Role.FOLLOWER)
        role[leader] = int(Role.LEADER)
        if lc.rejoin == "roster":
            roster = Roster(n, leader, horizon_steps=advert_horizon_steps(sc))
        controller = FollowerController(sc, path, leader, hop, tail=hierarchy.tail,
                                        stretch=hierarchy.stretch_m, roster=roster)
    avoid: ObstacleMotion | None = None
    election: ElectionState | None = None
    if sc.obstacles.shapes:
        # §III-C: Table IV on top of the controller; a leaderless swarm elects temporary leaders.
        avoid = ObstacleMotion(sc, path, obstacles_from_config(sc.obstacles.shapes))
        if lc.strategy is Strategy.LEADERLESS:
            election = ElectionState.empty(n)
            controller = RoleController(sc, path, hop)
    return Roles(controller, leader, hierarchy, avoid, election, role, hop, leader_seq,
                 claim_leader=np.full(n, -1, dtype=np.int64), claim_epoch=np.zeros(n, dtype=np.int64),
                 roster=roster)


def build_start(sc: Scenario) -> StartProtocol | None:
    """The distributed travel start (``run.start = "flood"``); None for the paper's oracle start."""
    if sc.run.start is not StartRule.FLOOD:
        return None
    rn, n = sc.run, sc.swarm.n_robots
    return StartProtocol(n, settle_speed_mps=SETTLED_FRACTION * sc.motion.v_max_mps, min_s=rn.init_min_s,
                         deadline_s=rn.init_max_s, delay_s=rn.start_delay_s,
                         hops=rn.start_hops if rn.start_hops is not None else max(1, n - 1))


@dataclass(frozen=True)
class HelloTiming:
    period_s: list[float]  # per robot (clock drift makes them differ)
    jitter_s: float
    phase_s: float | None  # None: each robot draws its own first phase


def hello_timing(sc: Scenario, streams: Streams) -> HelloTiming:
    """The HELLO schedule: ``radio.hello_period_s`` with clock drift and jitter, or — ideal information —
    one HELLO a microsecond before every control round."""
    n, period = sc.swarm.n_robots, sc.motion.control_period_s
    if sc.radio.channel is Channel.IDEAL:
        return HelloTiming([period] * n, 0.0, period - IDEAL_LEAD_S)
    return HelloTiming(clock_periods(sc.radio.hello_period_s, n, sc.faults.clock_drift_ppm,
                                     streams.generator("faults.clock")), sc.radio.hello_jitter_s, None)


def advert_horizon_steps(sc: Scenario) -> int:
    """How many rounds a round's advertised state is kept: a neighbour timeout's worth and two more
    (HELLOs still in flight), so every table row can still look up what its HELLO carried."""
    return math.ceil(sc.radio.neighbour_timeout_s / sc.motion.control_period_s) + 2


def build_hello_fields(sc: Scenario) -> AdvertisedValues:
    """The HELLO fields of ``radio.hello_fields``, each from its registry entry; their values are kept
    for a neighbour timeout's worth of rounds and two more (HELLOs still in flight). Two fields of one
    name are a one-line :class:`ScenarioError`."""
    fields = [HELLO_FIELDS.plugin_of(c, f"radio.hello_fields.{i}").build(c, HelloFieldContext(sc))
              for i, c in enumerate(sc.radio.hello_fields)]
    advertised = AdvertisedValues(fields, sc.swarm.n_robots, horizon_steps=advert_horizon_steps(sc))
    names = advertised.names
    if len(set(names)) < len(names):
        raise ScenarioError(f"radio.hello_fields: two fields share a name ({list(names)})")
    return advertised


def build_extra_metrics(sc: Scenario, path: Path) -> list[tuple[str, MetricConsumer]]:
    """(kind, consumer) of every ``run.metrics`` entry, each from its registry entry."""
    return [(m.kind, METRICS.plugin_of(m, f"run.metrics.{i}").build(m, MetricContext(sc, path)))
            for i, m in enumerate(sc.run.metrics)]
