"""One run, wired together: ``run(scenario, seed) -> RunResult``.

Data flows one way — scenario -> world + radio -> protocol -> control -> world — observed by a Recorder:

* N ``broadcast_hello`` processes (Thread A) hand HELLOs to the medium, which schedules their arrivals
  into the neighbour tables (Thread B);
* one ``integrate_motion`` process (Thread C, all robots vectorised) advances the true positions, lets
  each controller read its own table, sets velocities and refreshes the medium's spatial index;
* the run has two phases: *initialisation* (topology force only, until the true Rc-graph is biconnected
  and the swarm has settled) and *travel* (the clock for travel time starts here), which ends when every
  live robot has arrived or ``run.max_time_s`` passes.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import simpy

from netswarm import __version__
from netswarm.config import Scenario
from netswarm.control.motion import LeaderlessController
from netswarm.geometry.paths import build_path
from netswarm.metrics import MetricsAccumulator, RunMetrics, components, jain_index
from netswarm.protocol.hello import broadcast_hello
from netswarm.protocol.neighbours import NeighbourTables
from netswarm.radio.delay import build_delay_model
from netswarm.radio.loss import build_loss_chain
from netswarm.radio.medium import ChannelCounters, Medium
from netswarm.radio.packets import NO_HOP, Hello, Role
from netswarm.record.recorder import NullRecorder, Recorder, StepSnapshot
from netswarm.rng import Streams
from netswarm.world.deployment import deploy, deploy_lattice, is_biconnected
from netswarm.world.kinematics import integrate_motion
from netswarm.world.state import WorldState

__all__ = ["RunResult", "run"]

ProgressFn = Callable[[float, float], None]


@dataclass(frozen=True)
class RunResult:
    scenario: Scenario
    seed: int
    metrics: RunMetrics
    counters: ChannelCounters
    wall_time_s: float
    events_processed: int
    final_positions: np.ndarray = field(repr=False)
    arrival_times_s: np.ndarray = field(repr=False)
    version: str = __version__


class _Run:
    """Mutable state of one run; built and driven by :func:`run`."""

    def __init__(self, scenario: Scenario, seed: int, recorder: Recorder,
                 progress: ProgressFn | None) -> None:
        self.sc = scenario
        self.seed = seed
        self.rec = recorder
        self.progress = progress
        n = scenario.swarm.n_robots
        self.n = n
        streams = Streams(seed)
        self.path = build_path(scenario.path)
        rd, rc = scenario.motion.desired_distance_m, scenario.radio.range_m
        if scenario.swarm.deployment == "lattice":
            positions = deploy_lattice(n, dims=scenario.swarm.dimensions, source=self.path.source,
                                       spacing_m=scenario.swarm.deploy_spacing_m or rd)
        else:
            positions = deploy(n, dims=scenario.swarm.dimensions, source=self.path.source,
                               spacing_m=scenario.swarm.deploy_spacing_m or 0.8 * rd, range_m=rc,
                               rng=streams.generator("deployment"))
        self.world = WorldState(positions)
        self.env = simpy.Environment()
        self.tables = NeighbourTables(n, scenario.radio.neighbour_timeout_s)
        loss_rngs = {f"radio.loss.{i}": streams.generator(f"radio.loss.{i}")
                     for i in range(len(scenario.radio.loss))}
        self.medium = Medium(
            self.env, range_m=rc, max_speed_mps=scenario.motion.v_max_mps,
            period_s=scenario.motion.control_period_s,
            loss=build_loss_chain(scenario.radio.loss, n_robots=n, range_m=rc, rng_for=loss_rngs),
            delay=build_delay_model(scenario.radio.latency, streams.generator("radio.latency")),
            deliver=self.tables.receive,
        )
        self.medium.observer = recorder.medium_observer()
        self.controller = LeaderlessController(scenario, self.path)
        self.role = np.full(n, int(Role.LEADERLESS), dtype=np.int64)
        self.hop = np.full(n, NO_HOP, dtype=np.int64)
        self.metrics = MetricsAccumulator(n, rc, rd)
        self.travelling = False
        self.travel_start_s = float("nan")
        self.init_biconnected = False
        self.arrival_s = np.full(n, np.nan)
        self.done = False
        self.timed_out = False
        self.end_s = 0.0
        for i in range(n):
            self.env.process(broadcast_hello(
                self.env, i, period_s=scenario.radio.hello_period_s,
                jitter_s=scenario.radio.hello_jitter_s, rng=streams.generator("hello", i),
                make_hello=self.make_hello, transmit=self.medium.transmit, is_alive=self.is_alive))
        self.env.process(integrate_motion(self.env, scenario.motion.control_period_s, self.step))

    # ------------------------------------------------------------------------------- robot side
    def is_alive(self, robot: int) -> bool:
        return bool(self.world.alive[robot]) and not self.done

    def make_hello(self, robot: int, seq: int) -> Hello:
        now = self.env.now
        x, y, z = self.world.believed_position_at(robot, now)
        return Hello(robot, seq, now, x, y, z, int(self.role[robot]), int(self.hop[robot]),
                     bool(self.controller.arrived[robot]))

    # ------------------------------------------------------------------------------- the step
    def step(self, now: float) -> bool:
        sc, world = self.sc, self.world
        world.advance(now)
        added = self.tables.flush()
        expired = self.tables.expire(now)
        if added.added.shape[0] or expired.expired.shape[0]:
            self.rec.on_table_changes(now, added)
            self.rec.on_table_changes(now, expired)
        view = self.tables.view()
        believed = world.believed_positions()
        out = self.controller.step(believed, view, travelling=self.travelling, active=world.alive)
        world.vel = out.velocity
        pairs = self.medium.refresh(world.pos, world.vel, world.alive, now)
        src, dst, dist = pairs.true_pairs(sc.radio.range_m)

        if out.newly_arrived.shape[0]:
            self.arrival_s[out.newly_arrived] = now - self.travel_start_s
            for r in out.newly_arrived.tolist():
                self.rec.on_run_event(now, "arrived",
                                      {"robot": r, "travel_time_s": now - self.travel_start_s})

        connected = True
        if self.travelling:
            d = world.pos[view.owner] - world.pos[view.neighbour]
            connected = self.metrics.observe(
                alive=world.alive, src=src, dst=dst, dist=dist, near_dist=np.sqrt(pairs.a),
                table_keys=view.keys(self.n), table_age_s=now - view.heard_at_s,
                table_true_dist=np.sqrt(np.einsum("ij,ij->i", d, d)))
        if self.rec.wants_steps():
            self.rec.on_step(StepSnapshot(
                t_s=now, travelling=self.travelling, true_position=world.pos.copy(),
                believed_position=believed, velocity=out.velocity, f_guidance=out.f_guidance,
                f_topology=out.f_topology, f_resultant=out.f_resultant,
                alpha_ratio=self.controller.alpha_ratio, beta_ratio=self.controller.beta_ratio,
                next_waypoint=self.controller.next_waypoint, role=self.role, hop_index=self.hop,
                arrived=self.controller.arrived.copy(), alive=world.alive.copy(), connected=connected,
                table=view, true_src=src, true_dst=dst))
        if self.progress is not None:
            self.progress(now, sc.run.max_time_s)

        if not self.travelling:
            self._maybe_start_travel(now)
        elif bool((self.controller.arrived | ~world.alive).all()):
            self.done, self.end_s = True, now
            return False
        if now + sc.motion.control_period_s > sc.run.max_time_s:
            self.timed_out, self.done, self.end_s = True, True, now
            return False
        return True

    def _maybe_start_travel(self, now: float) -> None:
        sc = self.sc
        if now < sc.run.init_min_s:
            return
        speed = np.linalg.norm(self.world.vel, axis=1)
        settled = bool((speed <= 0.1 * sc.motion.v_max_mps).all())
        bic = is_biconnected(self.world.pos, sc.radio.range_m)
        if (bic and settled) or now >= sc.run.init_max_s:
            self.travelling = True
            self.travel_start_s = now
            self.init_biconnected = bic
            self.world.odometer_m[:] = 0.0
            self.rec.on_run_event(now, "travel_start", {"biconnected": bic, "settled": settled})

    # ------------------------------------------------------------------------------- results
    def finish(self, wall_s: float) -> RunResult:
        world = self.world
        alive = world.alive
        pairs = self.medium.pairs
        assert pairs is not None
        src, dst, _ = pairs.true_pairs(self.sc.radio.range_m)
        _, labels = components(self.n, src, dst, alive)
        alive_labels = labels[alive]
        member_loss = 0
        if alive_labels.shape[0]:
            member_loss = int(alive_labels.shape[0] - np.bincount(alive_labels).max())
        arrived = ~np.isnan(self.arrival_s) & alive
        dist = world.odometer_m[alive]
        mean_dist = float(dist.mean()) if dist.shape[0] else float("nan")
        ctr = self.medium.counters
        metrics = self.metrics.finish(
            n_robots=self.n,
            path_length_m=self.path.length_m,
            init_time_s=self.travel_start_s,
            init_biconnected=self.init_biconnected,
            arrived_fraction=float(arrived.sum() / max(1, int(alive.sum()))),
            travel_time_s=float(np.mean(self.arrival_s[arrived])) if arrived.any() else float("nan"),
            completion_time_s=float(np.max(self.arrival_s[arrived])) if arrived.any() else float("nan"),
            travel_distance_m=mean_dist,
            travel_efficiency=self.path.length_m / mean_dist if mean_dist > 0 else float("nan"),
            travel_variance_index=jain_index(dist),
            member_loss=member_loss,
            packets_sent=ctr.sent,
            packet_delivery_ratio=ctr.delivery_ratio,
            latency_mean_s=ctr.mean_latency_s,
            latency_max_s=ctr.latency_max_s,
            # The last control step, not env.now: HELLO processes wake once more before they stop.
            sim_time_s=self.end_s,
            timed_out=self.timed_out,
        )
        self.rec.on_run_event(self.end_s, "end", metrics.as_dict())
        return RunResult(self.sc, self.seed, metrics, ctr, wall_s, _events(self.env),
                         world.pos.copy(), self.arrival_s.copy())


def _events(env: simpy.Environment) -> int:
    # SimPy numbers every scheduled event from an itertools.count; its next value is the total so far.
    return int(next(env._eid))


def run(scenario: Scenario, seed: int | None = None, *, recorder: Recorder | None = None,
        progress: ProgressFn | None = None) -> RunResult:
    """Simulate ``scenario`` with ``seed`` (default: the scenario's own) and return its metrics."""
    s = scenario.seed if seed is None else seed
    rec = recorder if recorder is not None else NullRecorder()
    t0 = time.perf_counter()
    r = _Run(scenario, s, rec, progress)
    rec.on_run_event(0.0, "start", {"seed": s, "scenario": scenario.name})
    r.env.run()
    return r.finish(time.perf_counter() - t0)


def describe(result: RunResult) -> dict[str, Any]:
    """A JSON-ready record of a run: its metrics plus what identifies it."""
    return {
        "scenario": result.scenario.name,
        "seed": result.seed,
        "version": result.version,
        "wall_time_s": result.wall_time_s,
        "events_processed": result.events_processed,
        "metrics": result.metrics.as_dict(),
    }
