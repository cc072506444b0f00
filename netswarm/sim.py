"""One run, wired together: ``run(scenario, seed) -> RunResult``.

Data flows one way — scenario -> world + radio -> protocol -> control -> world — observed by a Recorder:

* N ``broadcast_hello`` processes (Thread A) hand HELLOs to the medium, which schedules their arrivals
  into the neighbour tables (Thread B);
* one ``integrate_motion`` process (Thread C, all robots vectorised) advances the true positions, lets
  each controller read its own table, sets velocities and refreshes the medium's spatial index;
* the run has two phases: *initialisation* (topology force only) and *travel*, which ends when every
  live robot has arrived or ``run.max_time_s`` passes. Each robot leaves initialisation by the
  distributed start of ``protocol.start`` (``run.start = "flood"``), or all at once when the true
  Rc-graph is biconnected and every robot has settled (``"oracle"``, the paper's assumption). The travel
  clock (travel time, the metrics) starts with the first robot to travel.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import simpy
from numpy.typing import NDArray

from netswarm.allocator import pad_heap
from netswarm.build import (
    SETTLED_FRACTION,
    build_extra_metrics,
    build_hello_fields,
    build_medium,
    build_roles,
    build_start,
    deploy_swarm,
    hello_timing,
    neighbour_tables,
)
from netswarm.config import NeighbourEstimate, Scenario, ScenarioError
from netswarm.control.avoidance import BoundaryEvent
from netswarm.control.contract import Controller
from netswarm.control.follower import FollowerController, RoleController
from netswarm.control.motion import ControlOutput, LeaderlessController
from netswarm.geometry.paths import build_path
from netswarm.metrics import RunMetrics
from netswarm.metrics.observer import RunMetricsObserver, StepFacts
from netswarm.protocol.election import step_election
from netswarm.protocol.hello import broadcast_hello
from netswarm.protocol.hello_fields import AdvertState
from netswarm.protocol.neighbours import TableView
from netswarm.radio.counters import ChannelCounters
from netswarm.radio.packets import NO_HOP, Hello, Role, hello_rows
from netswarm.radio.pairs import PairSet
from netswarm.record.recorder import NullRecorder, Recorder, StepSnapshot
from netswarm.result import RESERVED_NAMES, RunResult, describe
from netswarm.rng import Streams
from netswarm.world.deployment import is_biconnected
from netswarm.world.faults import fail_robots, gps_offsets
from netswarm.world.kinematics import integrate_motion
from netswarm.world.state import WorldState

__all__ = ["RunResult", "SwarmRun", "describe", "run"]  # RunResult and describe: netswarm.result

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

ProgressFn = Callable[[float, float], None]

class SwarmRun:
    """Mutable state of one run and its event loop; driven by :func:`run` to the end, or event by event by
    :class:`netswarm.simulation.Simulation`. Not a public API: its attributes change with the code."""

    def __init__(self, scenario: Scenario, seed: int, recorder: Recorder,
                 progress: ProgressFn | None) -> None:
        pad_heap()  # once per process: every step's arrays reuse heap pages (netswarm.allocator)
        self.sc = scenario
        self.seed = seed
        self.rec = recorder
        self.progress = progress
        n = scenario.swarm.n_robots
        self.n = n
        streams = Streams(seed)
        # ---- the parts (netswarm.build), each from its own table and random stream
        self.path = build_path(scenario.path)
        self.world = WorldState(deploy_swarm(scenario, self.path, streams))
        self.env = simpy.Environment()
        self.tables = neighbour_tables(scenario)
        self.medium = build_medium(self.env, scenario, streams, self.tables, self.travel_clock_s)
        self.medium.observer = recorder.medium_observer()
        roles = build_roles(scenario, self.path, self.world.pos)
        self.controller: Controller = roles.controller
        self.leader = roles.leader
        self.hierarchy = roles.hierarchy
        self.roster = roles.roster
        self._waited_for: set[int] = set()  # the members the leader waits for (leader.rejoin)
        self.avoid = roles.avoid
        self.election = roles.election
        self.role, self.hop, self.leader_seq = roles.role, roles.hop, roles.leader_seq
        self.claim_leader, self.claim_epoch = roles.claim_leader, roles.claim_epoch
        self.start = build_start(scenario)
        # Every built-in metric, judged on ground truth (the same observer the log reader feeds).
        self.observer = RunMetricsObserver(scenario, self.path, self.leader)
        # Extra metrics (run.metrics): consumers of every control step's snapshot (netswarm.plugins).
        self.extra_metrics = build_extra_metrics(scenario, self.path)
        # Plug-in HELLO fields (radio.hello_fields): what each robot advertises beyond the protocols' own.
        self.advertised = build_hello_fields(scenario)
        self.dead_reckoning = scenario.motion.neighbour_estimate is NeighbourEstimate.DEAD_RECKONING
        self.stretch_paced = scenario.leader.leader_wait in ("stretch", "depth_stretch")
        self._gps_rng = streams.generator("faults.gps")
        # ---- the run's own state: its phase, its clock, what it reports
        self.travelling = False  # the swarm's travel clock has started (some robot travels)
        self.started = np.zeros(n, dtype=bool)  # which robots travel
        self.all_started_s = float("nan")
        self.travel_start_s = float("nan")
        self.start_pos = self.world.pos.copy()
        self.init_biconnected = False
        self.arrival_s = np.full(n, np.nan)
        self.done = False
        self._sending = [True] * n  # world.alive as a list, for the HELLO processes
        self.timed_out = False
        self.end_s = 0.0
        self._step_count = 0
        self.protocol_events: list[tuple[float, str, dict[str, Any]]] = []
        self._advertised_step = -1
        self._advertised: list[tuple[int, int, bool, int, int, int]] = []
        self.travel_started = self.env.event()
        self.n_failed = 0
        self.events_processed = 0
        self.wall_s = 0.0  # time spent processing events
        self.last_step_s = 0.0
        # ---- the processes: failures, one HELLO process per robot, one integrator for all
        if scenario.faults.failures:
            ids = np.arange(n)
            self.env.process(fail_robots(
                self.env, scenario.faults.failures, travel_started=self.travel_started,
                candidates=lambda: ids[self.world.alive & (ids != self.leader)], fail=self.fail_robot,
                rng=streams.generator("faults.failures")))
        timing = hello_timing(scenario, streams)
        # The medium decides a period's HELLOs together where it can (radio.batch); a log, jammed
        # regions or a loss model that cannot draw for many at once take the per-packet path.
        self.medium.hello_rows = self.hello_rows
        self._advert_rows, self._advert_rows_step = np.zeros((0, 13)), -1
        why_not = self.medium.unbatchable_reason()
        self.medium.batched = why_not is None
        if scenario.radio.phy.kind != "range" and why_not is not None:
            # Airtime and collisions live on the batched path only: never let them be dropped silently.
            raise ScenarioError(f"radio.phy.kind: '{scenario.radio.phy.kind}' needs the batched medium, "
                                f"and {why_not}")
        send = self.medium.post if self.medium.batched else self.transmit_hello
        for i in range(n):
            self.env.process(broadcast_hello(
                self.env, i, period_s=timing.period_s[i], jitter_s=timing.jitter_s,
                rng=streams.generator("hello", i), send=send, is_alive=self.is_alive,
                phase_s=timing.phase_s))
        self.env.process(integrate_motion(self.env, scenario.motion.control_period_s, self.step))
        # The pair radius lets a log reader rebuild the medium's candidate pairs (closest approach).
        recorder.on_run_event(0.0, "start", {"seed": seed, "scenario": scenario.name,
                                             "pair_radius_m": self.medium.range_m + self.medium.margin_m})

    # ------------------------------------------------------------------------------- the event loop
    def peek(self) -> float:
        """When the next event happens (infinity once the run is over)."""
        return float(self.env.peek())

    def process_until(self, until_s: float = math.inf, max_events: int | None = None) -> None:
        """Process the events due before ``until_s`` (at most ``max_events`` of them), in SimPy's order.

        A loop of :meth:`simpy.Environment.step` rather than ``env.run(until=...)``, which would schedule
        an event of its own: the run's events are the same however it is driven."""
        env = self.env
        t0 = time.perf_counter()
        limit = math.inf if max_events is None else max_events
        # SimPy's own heap, read where env.peek() would read it: one call less per event, and the loop
        # runs once per HELLO (measured with the two changes of is_alive and JITTER_BLOCK: 10 % of an
        # N = 10,000 run).
        queue, step = env._queue, env.step
        done = 0
        try:
            while done < limit and queue and queue[0][0] < until_s:
                step()
                done += 1
        finally:
            self.events_processed += done
            self.wall_s += time.perf_counter() - t0

    # ------------------------------------------------------------------------------- robot side
    def is_alive(self, robot: int) -> bool:
        """Whether ``robot`` still sends (every HELLO asks: a list lookup, not a numpy scalar)."""
        return not self.done and self._sending[robot]

    def _event(self, t_s: float, kind: str, data: dict[str, Any]) -> None:
        """Report a protocol event to the recorder; keep it for the result unless it is a follower's
        share of an election (every robot reports its release: the leader's is the one to keep)."""
        self.rec.on_run_event(t_s, kind, data)
        if kind not in ("release", "yield") or data.get("was_leader"):
            self.protocol_events.append((t_s, kind, data))

    def _note_waits(self, now: float) -> None:
        """Rejoin's events (leader.rejoin): a member the travelling leader starts to wait for
        (``member_silent``), and how each wait ends — heard of again (``member_back``) or given up after
        ``rejoin_wait_s`` (``member_given_up``)."""
        ctrl, roster = self.controller, self.roster
        assert isinstance(ctrl, FollowerController) and roster is not None
        if not self.started[self.leader]:
            return
        waiting = set(ctrl.waiting_for().tolist())
        for r in sorted(waiting - self._waited_for):
            self._event(now, "member_silent", {"robot": r, "leader": self.leader})
        for r in sorted(self._waited_for - waiting):
            back = now - roster.heard_s[self.leader, r] <= self.sc.leader.member_timeout_s
            self._event(now, "member_back" if back else "member_given_up",
                        {"robot": r, "leader": self.leader})
        self._waited_for = waiting

    def travel_clock_s(self) -> float:
        """Seconds since the travel clock started (NaN before): the time base of injected faults."""
        return self.env.now - self.travel_start_s

    def fail_robot(self, robot: int) -> None:
        """Robot failure (paper §IV-D): it stops here and now, and neither sends nor hears again."""
        if not self.world.alive[robot]:
            return
        now = self.env.now
        self.medium.catch_up()  # the HELLOs sent so far went out from the world as it was
        self.world.stop(robot, now)
        self.world.alive[robot] = False
        self._sending[robot] = False
        self.n_failed += 1
        self.medium.mark_failed(robot)
        self.tables.drop_owner(robot)
        self.role[robot] = int(Role.FAILED)
        self._event(now, "failed", {"robot": robot, "travel_time_s": now - self.travel_start_s})

    def transmit_hello(self, robot: int, seq: int) -> None:
        """The per-packet path: build the HELLO now and let the medium decide it at once."""
        self.medium.transmit(self.make_hello(robot, seq))

    def _advertised_arrays(self) -> list[NDArray[Any]]:
        """Per robot, what its HELLOs carry beyond id, sequence, time and position (the protocols' state
        as of the last control step), one array per :class:`Hello` field from ``role`` to ``stretch_m``."""
        n = self.n
        start, hier, vel = self.start, self.hierarchy, self.world.vel
        return [self.role, self.hop, self.controller.arrived, self.leader_seq, self.claim_leader,
                self.claim_epoch,
                start.ready_hops if start is not None else np.zeros(n, dtype=np.int64),
                start.start_at_s if start is not None else np.full(n, np.inf),
                vel[:, 0], vel[:, 1], vel[:, 2],
                hier.tail if hier is not None else np.full(n, NO_HOP, dtype=np.int64),
                hier.stretch_m if hier is not None else np.zeros(n)]

    def hello_rows(self, t_s: FloatArray, senders: IntArray, seqs: IntArray) -> FloatArray:
        """The batched medium's HELLOs (``radio.packets.hello_rows``): the same fields as
        :meth:`make_hello` would have built for each at its send time."""
        if self._advert_rows_step != self._step_count:
            # One (fields, N) float array, transposed: a third of column_stack's cost at N = 30 and a sixth
            # at N = 10,000, the same values (every field converts to float64 as column_stack's astype
            # did). Left in Fortran order: the one row gather per step this feeds costs less than making
            # it C-contiguous again would (measured at N = 10,000: 26 + 118 us against 697 + 19).
            self._advert_rows = np.array(self._advertised_arrays(), dtype=np.float64).T
            self._advert_rows_step = self._step_count
        world = self.world
        return hello_rows(t_s, senders, seqs, t0_s=world.t0_s, believed_m=world.pos + world.gps_offset,
                          velocity_mps=world.vel, advertised=self._advert_rows,
                          advert_step=self._step_count)

    def make_hello(self, robot: int, seq: int) -> Hello:
        now = self.env.now
        x, y, z = self.world.believed_position_at(robot, now)
        if self._advertised_step != self._step_count:
            # What a HELLO advertises beyond position changes only at control steps: convert it once
            # per step rather than indexing numpy arrays on every HELLO.
            self._advertised = list(zip(*(a.tolist() for a in self._advertised_arrays()), strict=True))
            self._advertised_step = self._step_count
        return Hello(robot, seq, now, x, y, z, *self._advertised[robot], self._advertised_step)

    # ------------------------------------------------------------------------------- obstacles
    def _elect(self, now: float, view: TableView, believed: FloatArray) -> IntArray | None:
        """Algorithm 4.3's election round (leaderless swarms); returns who walks boundaries this round."""
        assert self.avoid is not None
        if not self.travelling:
            return None
        e = self.election
        if e is None:
            # The fixed leader walks boundaries once it travels.
            return np.array([self.leader] if self.started[self.leader] else [], dtype=np.int64)
        alive = self.world.alive
        ctrl = self.controller
        assert isinstance(ctrl, RoleController)
        was_leader = e.is_leader()
        detects = self.avoid.encounters(believed, ctrl.next_waypoint, alive & ~ctrl.arrived & self.started,
                                        now)
        bypassed = np.zeros(self.n, dtype=bool)
        for i in np.flatnonzero(was_leader).tolist():
            bypassed[i] = self.avoid.released(i)
        res = step_election(
            e, owner=view.owner, nb_claim_leader=view.claim_leader, nb_claim_epoch=view.claim_epoch,
            nb_beat=view.leader_seq, nb_hop=view.hop_index, detects=detects, bypassed=bypassed,
            alive=alive, now_s=now, lease_s=self.sc.obstacles.election_lease_s, max_index=self.n - 1)
        leaders, in_election = e.is_leader(), e.epoch > 0
        self.avoid.note_led(believed, in_election)
        self.avoid.hold_off(np.concatenate((res.released, res.expired)), now)
        ctrl.is_leader[:] = leaders
        ctrl.is_follower[:] = in_election & ~leaders
        self.hop[:] = e.hop
        self.claim_leader[:], self.claim_epoch[:], self.leader_seq[:] = e.advertised()
        self.role[:] = np.where(leaders, int(Role.LEADER),
                                np.where(in_election, int(Role.FOLLOWER), int(Role.LEADERLESS)))
        self.role[~alive] = int(Role.FAILED)
        for kind, robots in (("claim", res.claimed), ("yield", res.yielded), ("release", res.released),
                             ("election_timeout", res.expired)):
            for r in robots.tolist():
                self._event(now, kind, {"robot": r, "leader": int(e.leader[r]),
                                                  "epoch": int(max(e.epoch[r], e.done[r])),
                                                  "was_leader": bool(was_leader[r])})
        self.observer.observe_election(
            now, claimed=int(res.claimed.shape[0]), role=self.role, alive=alive,
            released=bool(was_leader[res.released].any()))
        return np.flatnonzero(leaders)

    def _avoid(self, now: float, out: ControlOutput, believed: FloatArray,
               walkers: IntArray) -> ControlOutput:
        """Table IV's motion: walkers go round obstacles, everyone is held off them."""
        assert self.avoid is not None
        ctrl = self.controller
        assert isinstance(ctrl, LeaderlessController)  # obstacles run the paper's controller (validated)
        out, events = self.avoid.adjust(out, believed, ctrl, walkers, self.world.alive)
        for ev in events:
            self._event(now, f"walk_{ev.event}", {
                "robot": ev.robot, "obstacle": ev.obstacle, "point": [float(v) for v in ev.point],
                "along": [float(v) for v in ev.along]})
            if ev.event is BoundaryEvent.HIT:
                self.observer.on_hit(ev.robot, ev.obstacle, ev.point, self.world.odometer_m)
            elif ev.event is BoundaryEvent.RESUME:
                self.observer.on_resume(ev.robot, ev.point, ev.along, self.world.odometer_m)
        return out

    # ------------------------------------------------------------------------------- the step
    def step(self, now: float) -> bool:
        """One control round (Thread C), in stages with one owner each: sense (tables and GPS), protocol
        (hop indices, elections), control (the controller, then Table IV), actuate (velocities, the
        medium's index), observe (arrivals, metrics, the recorder), then the phase: start or stop.
        Returns whether the run goes on."""
        # The period's HELLOs are decided from the world and the state they were sent from, before
        # either moves on (a no-op on the per-packet path).
        self.medium.catch_up()
        self._step_count += 1
        self.last_step_s = now
        view, believed = self._sense(now)
        # What the controller places its neighbours at: where they were heard, or dead-reckoned on.
        seen = view.dead_reckoned(now) if self.dead_reckoning else view
        walkers = self._protocol(now, view, seen, believed)
        out = self.controller.step(believed, seen, travelling=self.started, active=self.world.alive)
        if self.avoid is not None and walkers is not None:
            out = self._avoid(now, out, believed, walkers)
        pairs = self._actuate(now, out)
        self._observe(now, out, view, believed, pairs)
        if self.advertised:
            # What every HELLO until the next round carries (as the protocols' own fields: post-round).
            self.advertised.advertise(AdvertState(
                t_s=now, step=self._step_count, believed_position=believed, velocity=self.world.vel,
                role=self.role, hop_index=self.hop, arrived=self.controller.arrived, table=view))
        return self._phase(now, view)

    def _sense(self, now: float) -> tuple[TableView, FloatArray]:
        """The world moves to ``now``; arrivals due by now enter the tables, stale entries leave, GPS
        gives each robot its fix. Returns every table and every robot's believed position."""
        world, sc = self.world, self.sc
        world.advance(now)
        added = self.tables.flush()
        if self.n_failed:
            # Arrivals already in flight when a robot failed land in its table: a dead robot keeps none.
            self.tables.drop_owners(~world.alive)
        offsets = gps_offsets(sc.faults.gps, self.n, sc.swarm.dimensions, self._gps_rng)
        if offsets is not None:
            world.gps_offset[:] = offsets
            world.invalidate()
        expired = self.tables.expire(now)
        if added.added.shape[0] or expired.expired.shape[0]:
            self.rec.on_table_changes(now, added)
            self.rec.on_table_changes(now, expired)
        view = self.current_view()
        if self.advertised:
            self.advertised.forget(view)
        return view, world.believed_positions()

    def current_view(self) -> TableView:
        """Every robot's table as its controller reads it, plug-in HELLO fields included."""
        view = self.tables.view()
        return self.advertised.attach(view) if self.advertised else view

    def _protocol(self, now: float, view: TableView, seen: TableView,
                  believed: FloatArray) -> IntArray | None:
        """Hop indices (§III-B) and elections (Algorithm 4.3) from the tables; who walks boundaries."""
        if self.hierarchy is not None:
            # Stretches cost a distance per table row: worked out only where the leader paces by them.
            self.hierarchy.update(seen, now, believed if self.stretch_paced else None)
        if self.roster is not None:
            # The gossip merges what the HELLOs carried (positions as heard, not dead-reckoned).
            self.roster.update(view, now, self._step_count, believed)
            self._note_waits(now)
        return self._elect(now, view, believed) if self.avoid is not None else None

    def _actuate(self, now: float, out: ControlOutput) -> PairSet:
        """The robots take their commanded velocities; the medium re-indexes who may hear whom."""
        world = self.world
        world.set_velocity(out.velocity)
        return self.medium.refresh(world.pos, world.vel, world.alive, now)

    def _observe(self, now: float, out: ControlOutput, view: TableView, believed: FloatArray,
                 pairs: PairSet) -> None:
        """Arrivals, every metric (ground truth), the recorder's snapshot, progress."""
        world = self.world
        src, dst, dist = pairs.true_pairs(self.sc.radio.range_m)
        if out.newly_arrived.shape[0]:
            self.arrival_s[out.newly_arrived] = now - self.travel_start_s
            for r in out.newly_arrived.tolist():
                self.rec.on_run_event(now, "arrived",
                                      {"robot": r, "travel_time_s": now - self.travel_start_s})
        connected = self.observer.observe(StepFacts(
            t_s=now, travelling=self.travelling, position=world.pos, velocity=out.velocity, alive=world.alive,
            arrived=self.controller.arrived, hop_index=self.hop, role=self.role, odometer_m=world.odometer_m,
            src=src, dst=dst, dist=dist, near_dist=np.sqrt(pairs.a), table_keys=view.keys(self.n),
            table_heard_s=view.heard_at_s))
        if self.rec.wants_steps() or self.extra_metrics:
            snap = StepSnapshot(
                t_s=now, travelling=self.travelling, true_position=world.pos.copy(),
                believed_position=believed, velocity=out.velocity, f_guidance=out.f_guidance,
                f_topology=out.f_topology, f_resultant=out.f_resultant,
                alpha_ratio=self.controller.alpha_ratio, beta_ratio=self.controller.beta_ratio,
                next_waypoint=self.controller.next_waypoint, role=self.role, hop_index=self.hop.copy(),
                arrived=self.controller.arrived.copy(), alive=world.alive.copy(), connected=connected,
                table=view, true_src=src, true_dst=dst, odometer_m=world.odometer_m.copy())
            if self.rec.wants_steps():
                self.rec.on_step(snap)
            for _, consumer in self.extra_metrics:
                consumer.observe(snap)
        if self.progress is not None:
            self.progress(now, self.sc.run.max_time_s)

    def _phase(self, now: float, view: TableView) -> bool:
        """Initialisation ends robot by robot (the start rule); the run ends when every live robot has
        arrived or before a round would pass ``run.max_time_s``. Whether the run goes on."""
        if not self.started.all():
            self._start_travel(now, view)
        elif bool((self.controller.arrived | ~self.world.alive).all()):
            self.done, self.end_s = True, now
            self.medium.close(now)
            return False
        if now + self.sc.motion.control_period_s > self.sc.run.max_time_s:
            self.timed_out, self.done, self.end_s = True, True, now
            self.medium.close(now)
            return False
        return True

    def _start_travel(self, now: float, view: TableView) -> None:
        """End initialisation for the robots whose start has come (they travel from the next round)."""
        if self.start is None:
            self._oracle_start(now)
            return
        speed = np.linalg.norm(self.world.vel, axis=1)
        res = self.start.update(view, speed, self.world.alive, now)
        if res.ordered.shape[0]:
            # One event a round: robots that count to the cap together each order the same start time.
            self._event(now, "start_order", {"robots": res.ordered.tolist(),
                                             "start_at_s": float(self.start.start_at_s[res.ordered].min())})
        if res.started.shape[0] == 0:
            return
        if not self.travelling:
            settled = bool((speed[self.world.alive] <= SETTLED_FRACTION * self.sc.motion.v_max_mps).all())
            self._begin_travel(now, settled, is_biconnected(self.world.pos, self.sc.radio.range_m))
        self.started[res.started] = True
        if bool((self.started | ~self.world.alive).all()):
            self.started[:] = True
            self.all_started_s = now
            self._event(now, "all_started", {"skew_s": now - self.travel_start_s})

    def _oracle_start(self, now: float) -> None:
        """The paper's start (``run.start = "oracle"``): everyone at once, when the true Rc-graph is
        biconnected and every robot has settled, or at ``run.init_max_s``."""
        sc = self.sc
        if now < sc.run.init_min_s:
            return
        speed = np.linalg.norm(self.world.vel, axis=1)
        settled = bool((speed <= SETTLED_FRACTION * sc.motion.v_max_mps).all())
        if not settled and now < sc.run.init_max_s:
            return  # biconnectivity cannot end the phase yet: skip the graph check
        bic = is_biconnected(self.world.pos, sc.radio.range_m)
        if (bic and settled) or now >= sc.run.init_max_s:
            self._begin_travel(now, settled, bic)
            self.started[:] = True
            self.all_started_s = now

    def _begin_travel(self, now: float, settled: bool, bic: bool) -> None:
        """The travel clock starts: the first robot leaves initialisation. ``bic``: the true graph is
        biconnected now (for the metrics; no robot acts on it)."""
        self.travelling = True
        self.travel_start_s = now
        self.travel_started.succeed(now)
        self.init_biconnected = bic
        self.world.odometer_m[:] = 0.0
        self.start_pos = self.world.pos.copy()
        self._event(now, "travel_start", {"biconnected": bic, "settled": settled,
                                          "rule": str(self.sc.run.start)})

    # ------------------------------------------------------------------------------- results
    def metrics_so_far(self, counters: ChannelCounters) -> RunMetrics:
        """The run's metrics as of its last control step (the same folding at the end and mid-run)."""
        world = self.world
        pairs = self.medium.pairs
        assert pairs is not None
        src, dst, _ = pairs.true_pairs(self.sc.radio.range_m)
        return self.observer.fold(
            alive=world.alive, src=src, dst=dst, position=world.pos, odometer_m=world.odometer_m,
            start_position=self.start_pos, init_time_s=self.travel_start_s,
            init_biconnected=self.init_biconnected, arrival_s=self.arrival_s, counters=counters,
            # The last control step, not env.now: HELLO processes wake once more before they stop.
            sim_time_s=self.end_s if self.done else self.last_step_s, timed_out=self.timed_out,
            start_skew_s=self.all_started_s - self.travel_start_s)

    def extra_metrics_so_far(self) -> dict[str, float | int | bool | None]:
        """The extra metrics' values by name (NaN read as None: undefined is absent)."""
        out: dict[str, float | int | bool | None] = {}
        for kind, consumer in self.extra_metrics:
            for name, value in consumer.finish().items():
                if name in RESERVED_NAMES or name in out:
                    raise ValueError(f"run.metrics: metric {kind!r} returns {name!r}, a name already taken")
                out[name] = None if isinstance(value, float) and math.isnan(value) else value
        return out

    def finish(self) -> RunResult:
        """The result, once the event queue has run dry; reports the run's end to the recorder."""
        assert self.done and self.peek() == math.inf, "finish() before the run is over"
        ctr = self.medium.settle()
        metrics = self.metrics_so_far(ctr)
        extra = self.extra_metrics_so_far()
        self.rec.on_run_event(self.end_s, "end", {**metrics.as_dict(), **extra})
        return RunResult(self.sc, self.seed, metrics, ctr, self.wall_s, self.events_processed,
                         self.world.pos.copy(), self.arrival_s.copy(), events=tuple(self.protocol_events),
                         extra_metrics=extra)


def run(scenario: Scenario, seed: int | None = None, *, recorder: Recorder | None = None,
        progress: ProgressFn | None = None) -> RunResult:
    """Simulate ``scenario`` with ``seed`` (default: the scenario's own) and return its metrics."""
    s = scenario.seed if seed is None else seed
    t0 = time.perf_counter()
    r = SwarmRun(scenario, s, recorder if recorder is not None else NullRecorder(), progress)
    r.wall_s = time.perf_counter() - t0  # building the run counts, as it always has
    r.process_until()
    return r.finish()
