"""A run's metrics, fed by whoever watches the run: the simulation as it runs, or the log reader after.

Paper §IV-A's metrics, netswarm's network metrics, the hop-index metrics of the leader case
(:mod:`netswarm.metrics.hierarchy`) and the obstacle metrics of Table IV (:mod:`netswarm.metrics.obstacles`)
are all judged on ground truth, step by step. :class:`RunMetricsObserver` owns the three accumulators and
is the one place that knows which gets what, in which order: the simulation (:mod:`netswarm.sim`) and the
MCAP reader (:mod:`netswarm.record.replay`) both hand it the same facts of each control step
(:class:`StepFacts`) and the same walk and election events, and fold the result with :meth:`fold`, so a
metric recomputed from a log equals the run's bit for bit, and a new metric is wired once.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from netswarm.config import Scenario, Strategy
from netswarm.geometry.obstacles import obstacles_from_config
from netswarm.geometry.paths import Path
from netswarm.metrics import MetricsAccumulator, RunMetrics, fold_run
from netswarm.metrics.hierarchy import HopMetricsAccumulator
from netswarm.metrics.obstacles import ObstacleMetricsAccumulator
from netswarm.metrics.sets import entry_offsets
from netswarm.radio.counters import ChannelCounters

__all__ = ["RunMetricsObserver", "StepFacts"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class StepFacts:
    """What a control step leaves behind, as the run has it and as its log records it.

    ``src``/``dst``/``dist`` are the true Rc-links of the step and ``near_dist`` the distances of all
    the medium's candidate pairs (``PairSet.true_pairs`` and ``sqrt(PairSet.a)``); ``table_keys``
    (owner * N + neighbour) and ``table_heard_s`` describe every robot's table after the step's expiry;
    ``velocity`` is the round's commands; ``odometer_m`` the distance each robot travelled.
    """

    t_s: float
    travelling: bool
    position: FloatArray
    velocity: FloatArray
    alive: BoolArray
    arrived: BoolArray
    hop_index: IntArray
    role: IntArray
    odometer_m: FloatArray
    src: IntArray
    dst: IntArray
    dist: FloatArray
    near_dist: FloatArray
    table_keys: IntArray
    table_heard_s: FloatArray


class RunMetricsObserver:
    """Every built-in metric of one run of ``scenario``; ``leader`` is the fixed leader (-1: none)."""

    def __init__(self, scenario: Scenario, path: Path, leader: int) -> None:
        n = scenario.swarm.n_robots
        self.sc, self.path, self.n, self.leader = scenario, path, n, leader
        self.metrics = MetricsAccumulator(n, scenario.radio.range_m, scenario.motion.desired_distance_m,
                                          scenario.motion.control_period_s)
        self.hop: HopMetricsAccumulator | None = None
        if scenario.leader.strategy is not Strategy.LEADERLESS:
            self.hop = HopMetricsAccumulator(n, leader, path)
        self.obstacles: ObstacleMetricsAccumulator | None = None
        if scenario.obstacles.shapes:
            self.obstacles = ObstacleMetricsAccumulator.for_scenario(
                scenario, obstacles_from_config(scenario.obstacles.shapes))

    # ------------------------------------------------------------------------------- obstacle events
    def on_hit(self, robot: int, obstacle: int, point: FloatArray, odometer_m: FloatArray) -> None:
        if self.obstacles is not None:
            self.obstacles.on_hit(robot, obstacle, point, odometer_m)

    def on_resume(self, robot: int, point: FloatArray, along: FloatArray, odometer_m: FloatArray) -> None:
        if self.obstacles is not None:
            self.obstacles.on_resume(robot, point, along, odometer_m)

    def observe_election(self, t_s: float, *, claimed: int, role: IntArray, alive: BoolArray,
                         released: bool) -> None:
        if self.obstacles is not None:
            self.obstacles.observe_election(t_s, claimed=claimed, role=role, alive=alive, released=released)

    # ------------------------------------------------------------------------------- the step
    def observe(self, f: StepFacts) -> bool:
        """Fold in one control step (after its walk and election events); whether the true Rc-graph was
        connected (True before travel, when nothing is judged)."""
        src, dst, dist = f.src, f.dst, f.dist
        if self.hop is not None:
            self.hop.observe(f.t_s, f.hop_index, f.alive, src, dst, f.position, travelling=f.travelling)
        if not f.travelling:
            return True
        d = entry_offsets(f.position, f.table_keys, self.n)
        connected = self.metrics.observe(
            alive=f.alive, src=src, dst=dst, dist=dist, near_dist=f.near_dist,
            table_keys=f.table_keys, table_age_s=f.t_s - f.table_heard_s,
            table_true_dist=np.sqrt(np.einsum("ij,ij->i", d, d)), velocity=f.velocity,
            moving=f.alive & ~f.arrived)
        if self.obstacles is not None:  # after self.metrics: it reads its counts
            self.obstacles.observe(f.position, f.alive, f.odometer_m, f.arrived, self.metrics)
        return connected

    # ------------------------------------------------------------------------------- the end
    def fold(self, *, alive: BoolArray, src: IntArray, dst: IntArray, position: FloatArray,
             odometer_m: FloatArray,
             start_position: FloatArray, init_time_s: float, init_biconnected: bool, arrival_s: FloatArray,
             counters: ChannelCounters, sim_time_s: float, timed_out: bool,
             start_skew_s: float) -> RunMetrics:
        """The run's :class:`RunMetrics` from the accumulators and the state it ended in (``src``/``dst``:
        the true Rc-links at the end; ``arrival_s``: declared arrivals on the travel clock, NaN if none)."""
        extra: dict[str, Any] = {}
        if self.hop is not None:
            extra.update(self.hop.finish())
        if self.obstacles is not None:
            extra.update(self.obstacles.finish())
        return fold_run(
            self.metrics, n_robots=self.n, path=self.path, range_m=self.sc.radio.range_m,
            init_time_s=init_time_s, init_biconnected=init_biconnected, alive=alive, src=src, dst=dst,
            true_pos=position, start_pos=start_position, odometer_m=odometer_m,
            arrival_s=arrival_s, counters=counters, sim_time_s=sim_time_s, timed_out=timed_out,
            strategy=str(self.sc.leader.strategy), leader_id=self.leader, start_skew_s=start_skew_s,
            **extra)
