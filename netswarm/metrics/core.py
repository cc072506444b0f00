"""The paper's metrics (§IV-A) and the network/protocol metrics netswarm adds, as pure functions.

Motion metrics, all on ground truth: travel time T_travel (mean of the truly arrived robots' arrival
times; plus completion, the last one), travel distance L_travel (mean odometer), travel efficiency
E_ff = path length / L_travel, travel variance index L_var (Jain's index, eq. 8), topology stability S_ta
(eq. 9, read as Mean_i{1 - sum_j u_j^i / Q}, on the neighbour tables), fraction of control steps with a
connected true Rc-graph, whether it was ever split (disconnected at any control step of travel) and for
how long at most (the longest run of consecutive disconnected steps, in seconds of the control period),
member loss at the end, deviation of true neighbour distances from Rd, and the closest approach of two
robots.

*Arrival* is what a robot decides on its belief (it stops); a metric counts it only if it is true
(:func:`true_arrivals`). A metric that is undefined for a run is NaN (null in JSON and the store, "n/a"
in the table), never a number: T without an arrival; completion, L, E_ff and L_var unless every live
robot truly arrived (the paper's "collective motion process" is then complete).

Because the back of a swarm stops a swarm-width short of T (docs/paper-notes.md, "Stopping"), L_travel
undercounts the way to T and E_ff can exceed 1. Two progress-based metrics say what the swarm did along P:
``travel_efficiency_progress`` = sum over robots of the progress each made along P (from its own start)
/ sum of distance travelled (<= 1 on a line; on a bend a robot on the inside can make more progress along
the centre line than it travels), and ``travel_distance_to_t_m`` = mean of (distance travelled + distance
still to go along P to T).

Network metrics: packet delivery ratio and latency (from the medium's counters: a reception counts as
delivered only if it arrived within the run; the ratio is NaN when nothing was in range, the latencies NaN
when nothing was delivered), and how stale and wrong the tables are: age of entries, true in-range
neighbours missing from a table, entries for robots that are out of range.

:class:`MetricsAccumulator` keeps O(N) running state — nothing grows with run length.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from netswarm.geometry.paths import Path, progress_m
from netswarm.metrics.sets import GraphMemo, changed_owners, component_minima, count_present
from netswarm.radio.counters import ChannelCounters

__all__ = ["MetricsAccumulator", "RunMetrics", "component_minima", "components", "fold_run", "jain_index",
           "true_arrivals"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


def jain_index(values: FloatArray) -> float:
    """Eq. (8): (sum x)^2 / (N sum x^2); 1 when all equal, 1/N at worst."""
    x = np.asarray(values, dtype=float)
    if x.shape[0] == 0:
        return float("nan")
    top = float(np.abs(x).max())
    if top > 0.0:
        x = x / top  # the index is scale-free; scaling keeps tiny distances from underflowing in x^2
    denom = x.shape[0] * float(np.dot(x, x))
    return float(x.sum() ** 2 / denom) if denom > 0 else 1.0


def components(n: int, src: IntArray, dst: IntArray, nodes: BoolArray) -> tuple[int, IntArray]:
    """Connected components of the graph on ``nodes``: (count, labels 0..k-1 in order of each
    component's smallest member). Robots outside ``nodes`` are singletons."""
    uniq, inverse = np.unique(component_minima(n, src, dst, nodes), return_inverse=True)
    return int(uniq.shape[0]), inverse.astype(np.int64)


@dataclass(frozen=True)
class RunMetrics:
    """One run's results; every field is a plain number so the record can go to JSON or SQLite."""

    n_robots: int
    path_length_m: float
    init_time_s: float
    init_biconnected: bool
    arrived_fraction: float
    travel_time_s: float
    completion_time_s: float
    travel_distance_m: float
    travel_efficiency: float
    travel_variance_index: float
    topology_stability: float
    connected_fraction: float
    ever_split: bool
    longest_split_s: float
    member_loss: int
    false_arrivals: int
    progress_mean_m: float  # progress made along P, from each robot's own start
    travel_efficiency_progress: float
    travel_distance_to_t_m: float
    neighbour_deviation_mean_m: float
    neighbour_deviation_max_m: float
    final_neighbour_deviation_mean_m: float
    closest_approach_m: float
    packets_sent: int
    packet_delivery_ratio: float
    latency_mean_s: float
    latency_max_s: float
    table_age_mean_s: float
    table_missing_fraction: float
    table_out_of_range_fraction: float
    control_steps: int
    sim_time_s: float
    timed_out: bool
    # The leader/follower organisation (§III-B; netswarm.metrics.hierarchy). Leaderless runs keep these
    # values: no leader, no indices.
    strategy: str = "leaderless"
    leader_id: int = -1
    hop_correct_fraction: float = math.nan
    hop_settle_s: float = math.nan
    lost_leader_max: int = 0
    lost_leader_final: int = 0
    hop_phantom_steps: int = 0
    hop_index_max: int = -1
    leader_front_s: float = math.nan
    # Obstacles and the temporary-leader election (§III-C; netswarm.metrics.obstacles). Runs without
    # obstacles keep these values.
    robots_inside_obstacle: int = 0
    obstacle_clearance_min_m: float = math.nan
    bypasses: int = 0
    obstacle_efficiency: float = math.nan  # = obstacle_efficiency_walker, the paper's E_oa
    obstacle_efficiency_walker: float = math.nan
    obstacle_efficiency_swarm: float = math.nan
    topology_stability_bypass: float = math.nan
    election_claims: int = 0
    election_competing_max: int = 0
    election_converge_s: float = math.nan
    election_return_s: float = math.nan
    # Travel start (protocol.start): seconds from the first robot's start to the last one's; 0 under the
    # oracle, which starts everyone at once; NaN if some live robot never started.
    start_skew_s: float = math.nan
    # Chatter: mean |v(t) - v(t - dt)| per control round over robots moving in both rounds (m/s); stale
    # tables make a robot's command jump as entries refresh (docs/message-loss.md, "Staleness").
    velocity_change_mean_mps: float = math.nan
    # In-range HELLO receptions lost, by reason, as shares of those in range (radio.loss's models; and
    # with radio.phy = "protocol" or "sinr", collisions, half-duplex and SINR: docs/channel.md). NaN:
    # nothing in range.
    lost_channel_fraction: float = math.nan
    lost_collision_fraction: float = math.nan
    lost_half_duplex_fraction: float = math.nan
    lost_below_sinr_fraction: float = math.nan

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


class MetricsAccumulator:
    """Per-step observations during travel, folded into running sums."""

    def __init__(self, n_robots: int, range_m: float, desired_m: float, control_period_s: float) -> None:
        self.n = n_robots
        self.range_m = range_m
        self.desired_m = desired_m
        self.control_period_s = control_period_s
        self.steps = 0
        self.connected_steps = 0
        self.split_steps_run = 0  # consecutive disconnected steps up to the last one observed
        self.split_steps_longest = 0
        self.changes = np.zeros(n_robots, dtype=np.int64)
        self._prev_keys: IntArray | None = None
        self._connected: GraphMemo[bool] = GraphMemo()
        self.dev_sum = 0.0
        self.dev_count = 0
        self.dev_max = 0.0
        self.closest_m = math.inf
        self.age_sum = 0.0
        self.age_count = 0
        self.true_links = 0
        self.missing_links = 0
        self.table_entries = 0
        self.out_of_range_entries = 0
        self.last_dev_mean = float("nan")
        self._prev_vel: FloatArray | None = None
        self._prev_moving: BoolArray | None = None
        self.dv_sum = 0.0
        self.dv_count = 0

    def observe(self, *, alive: BoolArray, src: IntArray, dst: IntArray, dist: FloatArray,
                near_dist: FloatArray, table_keys: IntArray, table_age_s: FloatArray,
                table_true_dist: FloatArray, velocity: FloatArray | None = None,
                moving: BoolArray | None = None) -> bool:
        """Fold in one control step; returns whether the true Rc-graph was connected. ``velocity`` (the
        round's commands) and ``moving`` (alive, not arrived) feed the chatter metric."""
        n = self.n
        self.steps += 1
        if velocity is not None and moving is not None:
            if self._prev_vel is not None and self._prev_moving is not None:
                both = moving & self._prev_moving
                if both.any():
                    dv = velocity[both] - self._prev_vel[both]
                    self.dv_sum += float(np.sqrt(np.einsum("ij,ij->i", dv, dv)).sum())
                    self.dv_count += int(both.sum())
            self._prev_vel, self._prev_moving = velocity.copy(), moving.copy()
        # Connected iff every live robot's component has the same smallest member. The true graph is
        # usually the same as one round ago (a stable topology): then so is the answer.
        def search() -> bool:
            alive_min = component_minima(n, src, dst, alive)[alive]
            return alive_min.shape[0] == 0 or bool((alive_min == alive_min[0]).all())

        connected = self._connected.get(src, dst, alive, search)
        self.connected_steps += int(connected)
        self.split_steps_run = 0 if connected else self.split_steps_run + 1
        self.split_steps_longest = max(self.split_steps_longest, self.split_steps_run)

        # eq. (9): u_j^i = 1 when robot i's neighbour set differs from the previous round's.
        if self._prev_keys is not None and not np.array_equal(self._prev_keys, table_keys):
            self.changes[changed_owners(self._prev_keys, table_keys, n)] += 1
        self._prev_keys = table_keys

        if dist.shape[0]:
            dev = np.abs(dist - self.desired_m)
            self.dev_sum += float(dev.sum())
            self.dev_count += int(dev.shape[0])
            self.dev_max = max(self.dev_max, float(dev.max()))
            self.last_dev_mean = float(dev.mean())
        if near_dist.shape[0]:
            self.closest_m = min(self.closest_m, float(near_dist.min()))

        self.age_sum += float(table_age_s.sum())
        self.age_count += int(table_age_s.shape[0])
        true_keys = src * n + dst  # receiver src hears sender dst: symmetric, so either order
        self.true_links += int(true_keys.shape[0])
        # Both key lists are sorted (true pairs come by sender, then receiver) and unique.
        self.missing_links += int(true_keys.shape[0]) - count_present(table_keys, true_keys)
        self.table_entries += int(table_keys.shape[0])
        self.out_of_range_entries += int((table_true_dist > self.range_m).sum())
        return connected

    def stability(self) -> float:
        if self.steps <= 1:
            return 1.0
        q = self.steps - 1
        return float(np.mean(1.0 - self.changes / q))

    def stability_mark(self) -> tuple[IntArray, int]:
        """The eq. (9) counts so far: (per-robot rounds with a changed neighbour set, rounds compared).
        Two marks' difference is eq. (9)'s sum and Q over the rounds between them (a bypass window)."""
        return self.changes.copy(), max(self.steps - 1, 0)

    def finish(self, **fields: Any) -> RunMetrics:
        return RunMetrics(
            topology_stability=self.stability(),
            connected_fraction=self.connected_steps / self.steps if self.steps else 1.0,
            ever_split=self.split_steps_longest > 0,
            longest_split_s=self.split_steps_longest * self.control_period_s,
            neighbour_deviation_mean_m=self.dev_sum / self.dev_count if self.dev_count else float("nan"),
            neighbour_deviation_max_m=self.dev_max,
            final_neighbour_deviation_mean_m=self.last_dev_mean,
            closest_approach_m=self.closest_m,
            table_age_mean_s=self.age_sum / self.age_count if self.age_count else float("nan"),
            table_missing_fraction=self.missing_links / self.true_links if self.true_links else 0.0,
            table_out_of_range_fraction=(self.out_of_range_entries / self.table_entries
                                         if self.table_entries else 0.0),
            control_steps=self.steps,
            velocity_change_mean_mps=self.dv_sum / self.dv_count if self.dv_count else float("nan"),
            **fields,
        )


def true_arrivals(path: Path, true_pos: FloatArray, progress: FloatArray, declared: BoolArray,
                  range_m: float) -> BoolArray:
    """Which robots that *declared* arrival (stopped by their own belief) have truly arrived.

    Ground truth applies the stopping rule's own structure to true positions: a robot truly at T is one
    whose true progress along P is within Rc of the path's length; a robot that stopped by rule 2 (an
    arrived neighbour close by) has truly arrived if it truly stands within Rc of one that truly has.
    A robot stopped far from T by a wrong belief (large GPS error) is not counted.
    """
    arrived = declared & (progress >= path.length_m - range_m)
    while True:
        rest = np.flatnonzero(declared & ~arrived)
        if rest.shape[0] == 0 or not arrived.any():
            return arrived
        d, _ = cKDTree(true_pos[arrived]).query(true_pos[rest], distance_upper_bound=range_m)
        joined = rest[np.isfinite(d)]
        if joined.shape[0] == 0:
            return arrived
        arrived[joined] = True


def fold_run(acc: MetricsAccumulator, *, n_robots: int, path: Path, range_m: float, init_time_s: float,
             init_biconnected: bool, alive: BoolArray, src: IntArray, dst: IntArray, true_pos: FloatArray,
             start_pos: FloatArray, odometer_m: FloatArray, arrival_s: FloatArray,
             counters: ChannelCounters, sim_time_s: float, timed_out: bool, **extra: Any) -> RunMetrics:
    """A run's :class:`RunMetrics` from its accumulator and its final state — the one folding shared by
    the simulation and the log reader, so that both give the same numbers.

    ``src``/``dst`` are the true Rc-links at the end (member loss: live robots outside the largest
    component); ``arrival_s`` holds each robot's declared arrival on the travel clock (NaN: not
    arrived), which counts only where :func:`true_arrivals` confirms it; ``true_pos`` the final true
    positions.
    """
    _, labels = components(n_robots, src, dst, alive)
    alive_labels = labels[alive]
    member_loss = 0
    if alive_labels.shape[0]:
        member_loss = int(alive_labels.shape[0] - np.bincount(alive_labels).max())
    declared = ~np.isnan(arrival_s) & alive
    progress = progress_m(path, true_pos, hint_m=odometer_m)
    arrived = true_arrivals(path, true_pos, progress, declared, range_m)
    made = progress - progress_m(path, start_pos, hint_m=np.zeros(n_robots))
    n_alive = int(alive.sum())
    complete = n_alive > 0 and bool(arrived[alive].all())
    dist = odometer_m[alive]
    mean_dist = float(dist.mean()) if dist.shape[0] else math.nan
    done = made[alive]
    nan = math.nan
    return acc.finish(
        n_robots=n_robots,
        path_length_m=path.length_m,
        init_time_s=init_time_s,
        init_biconnected=init_biconnected,
        arrived_fraction=float(arrived.sum() / n_alive) if n_alive else nan,
        travel_time_s=float(np.mean(arrival_s[arrived])) if arrived.any() else nan,
        completion_time_s=float(np.max(arrival_s[arrived])) if complete else nan,
        travel_distance_m=mean_dist if complete else nan,
        travel_efficiency=path.length_m / mean_dist if complete and mean_dist > 0 else nan,
        travel_variance_index=jain_index(dist) if complete else nan,
        member_loss=member_loss,
        false_arrivals=int(np.count_nonzero(declared & ~arrived)),
        progress_mean_m=float(done.mean()) if done.shape[0] else nan,
        travel_efficiency_progress=float(done.sum() / dist.sum()) if dist.sum() > 0 else nan,
        travel_distance_to_t_m=(float(np.mean(dist + (path.length_m - progress[alive])))
                                if dist.shape[0] else nan),
        packets_sent=counters.sent,
        packet_delivery_ratio=counters.delivery_ratio,
        lost_channel_fraction=counters.share_of_in_range(counters.lost_channel),
        lost_collision_fraction=counters.share_of_in_range(counters.lost_collision),
        lost_half_duplex_fraction=counters.share_of_in_range(counters.lost_half_duplex),
        lost_below_sinr_fraction=counters.share_of_in_range(counters.lost_below_sinr),
        latency_mean_s=counters.mean_latency_s,
        latency_max_s=counters.max_latency_s,
        sim_time_s=sim_time_s,
        timed_out=timed_out,
        **extra,
    )
