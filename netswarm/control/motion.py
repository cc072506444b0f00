"""Thread C of Table II: the leaderless motion controller, one vectorised round for every robot.

Each robot, from its own believed position, its next waypoint and its own neighbour table only:

1. advances its waypoint index (``motion.waypoint_rule``) — "moves towards P_{i+1} after it visits P_i";
2. updates its ratios by the self-adaptive rules (Table II; ``control.adaptive``);
3. computes F_G (eq. 1), F_T (eqs. 2-4) and F_RS (eq. 5) and the velocity (eq. 6);
4. stops once it has arrived: within ``arrival_radius_m`` of T, or — the paper's "the network iteratively
   stops around the destination" — on its last leg and within ``stop_distance_m`` (default Rd) of a
   neighbour whose HELLO says it has arrived. Arrived robots hold still and keep beaconing.

During initialisation robots feel the topology force only, which spreads the random deployment toward
the desired spacing. Each robot leaves initialisation on its own (``travelling`` is per robot: the
distributed start of ``protocol.start`` reaches robots at different rounds).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from netswarm.config import PaperControl, Scenario, WaypointRule
from netswarm.control import kernels
from netswarm.control.adaptive import update_ratios, weights_from_ratio
from netswarm.control.forces import (
    guidance_force,
    lane_guidance_force,
    resultant_force,
    topology_force,
    velocity_from_force,
)
from netswarm.geometry.paths import Path
from netswarm.plugins import CONTROLLERS, Plugin
from netswarm.protocol.neighbours import TableView

__all__ = ["SETTLED_FRACTION", "ControlOutput", "LeaderlessController", "advance_waypoints",
           "repair_lonely_edges"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


def advance_waypoints(position: FloatArray, next_index: IntArray, waypoints: FloatArray, *,
                      rule: WaypointRule, radius_m: float) -> IntArray:
    """New next-waypoint indices: skip every intermediate waypoint already visited.

    The destination (last waypoint) is never skipped here: reaching it is arrival, decided separately.
    """
    idx = next_index.copy()
    last = waypoints.shape[0] - 1
    for _ in range(last):
        cand = np.flatnonzero(idx < last)
        if cand.shape[0] == 0:
            break
        at = idx.take(cand)
        target = waypoints.take(at, axis=0)
        offset = position.take(cand, axis=0) - target
        visited = np.einsum("ij,ij->i", offset, offset) <= radius_m * radius_m
        if rule is WaypointRule.PASSED:
            # Within radius_m of the plane through P_{i+1} perpendicular to P_i P_{i+1}, or beyond it.
            seg = target - waypoints.take(at - 1, axis=0)
            seg_len = np.sqrt(np.einsum("ij,ij->i", seg, seg))
            visited |= np.einsum("ij,ij->i", offset, seg) >= -radius_m * seg_len
        if not visited.any():
            break
        idx[cand[visited]] += 1
    return idx


def repair_lonely_edges(view: TableView, diff: FloatArray, dist: FloatArray,
                        f_a_edge: FloatArray, f_r_edge: FloatArray, n_robots: int,
                        scenario: Scenario, initialising: BoolArray | None = None) -> None:
    """Initialisation repair (``run.init_repair``): a robot whose table holds one neighbour hangs on a
    cut vertex; it is pulled to ``init_repair_fraction`` Rd of that neighbour instead of Rd, closer to
    the neighbour's own neighbours, so that it gains a second link. Edits the edge forces in place.
    ``initialising`` (default: everyone) masks the robots still in initialisation."""
    lonely = np.bincount(view.owner, minlength=n_robots)[view.owner] == 1
    if initialising is not None:
        lonely &= initialising[view.owner]
    if not lonely.any():
        return
    m = scenario.motion
    rd = m.desired_distance_m
    f_a, f_r = kernels.edge_forces(diff[lonely], dist[lonely],
                                   desired_m=scenario.run.init_repair_fraction * rd,
                                   range_m=scenario.radio.range_m, repulsion_m3=m.repulsion_m3,
                                   law=m.attraction, spring_gain=m.spring_gain)
    f_a_edge[lonely], f_r_edge[lonely] = f_a, f_r


# A robot has settled when its speed is at most this fraction of V_max (both start rules, and the
# settled follower's stop of leader.follower_stop).
SETTLED_FRACTION = 0.1


@dataclass(frozen=True)
class ControlOutput:
    velocity: FloatArray
    f_guidance: FloatArray
    f_topology: FloatArray
    f_resultant: FloatArray
    newly_arrived: IntArray


class LeaderlessController:
    """Table II for all robots at once; per-robot state is held in arrays indexed by robot id.

    The same round serves swarms with leaders (``control.follower``): ``is_follower`` marks robots that
    run Table III instead — no guidance force, attraction only from rows :meth:`_attraction` keeps, only
    alpha adapted, stopping by rule 2 alone — and ``knows_path`` the robots whose waypoint index is kept
    current. A leaderless swarm has no followers, and then the round is Table II exactly.
    """

    def __init__(self, scenario: Scenario, path: Path) -> None:
        n = scenario.swarm.n_robots
        self.cfg = scenario
        self.path = path
        self._last_leg: tuple[FloatArray, float] | None = None
        self.n = n
        self.next_waypoint = np.ones(n, dtype=np.int64) if path.n_waypoints > 1 else np.zeros(n, np.int64)
        self.alpha_ratio = np.full(n, scenario.adaptive.initial_alpha_ratio)
        self.beta_ratio = np.full(n, scenario.adaptive.initial_beta_ratio)
        self.arrived = np.zeros(n, dtype=bool)
        m = scenario.motion
        self.stop_distance_m = m.stop_distance_m if m.stop_distance_m is not None else m.desired_distance_m
        self.is_leader = np.zeros(n, dtype=bool)
        self.is_follower = np.zeros(n, dtype=bool)
        self.knows_path = np.ones(n, dtype=bool)

    def _attraction(self, view: TableView, f_a_edge: FloatArray, travelling: BoolArray) -> FloatArray:
        """The attractive edge forces that count (eq. (4): all of them)."""
        return f_a_edge

    def step(self, believed: FloatArray, view: TableView, *, travelling: bool | BoolArray,
             active: BoolArray) -> ControlOutput:
        """One control round. ``active`` masks robots that are alive; others get zero velocity.
        ``travelling`` (one flag for all, or one per robot) marks robots past initialisation; the others
        feel the topology force only."""
        m = self.cfg.motion
        n = self.n
        if isinstance(travelling, bool):
            all_travel = any_travel = travelling
            travelling = np.full(n, travelling)
        else:
            if not (isinstance(travelling, np.ndarray) and travelling.dtype == np.bool_
                    and travelling.shape == (n,)):  # the run's own flags pass as they are
                travelling = np.broadcast_to(np.asarray(travelling, dtype=bool), (n,))
            all_travel = bool(travelling.all())
            any_travel = all_travel or bool(travelling.any())
        wp = self.path.waypoints
        rd, rc = m.desired_distance_m, self.cfg.radio.range_m

        diff = kernels.relative_positions(view.position, believed, view.owner)
        dist = np.sqrt(np.einsum("ij,ij->i", diff, diff))
        f_a_edge, f_r_edge = kernels.edge_forces(diff, dist, desired_m=rd, range_m=rc,
                                                 repulsion_m3=m.repulsion_m3, law=m.attraction,
                                                 spring_gain=m.spring_gain)
        if not all_travel and self.cfg.run.init_repair:
            repair_lonely_edges(view, diff, dist, f_a_edge, f_r_edge, n, self.cfg,
                                None if not any_travel else ~travelling)
        sum_a = kernels.sum_by_owner(view.owner, self._attraction(view, f_a_edge, travelling), n)
        sum_r = kernels.sum_by_owner(view.owner, f_r_edge, n)

        # Robots with a guidance force: every travelling robot, unless some follow. A slice when all, so
        # the common leaderless round indexes nothing.
        has_followers = bool(self.is_follower.any())
        guided: slice | IntArray = (np.flatnonzero(~self.is_follower & travelling)
                                    if has_followers or not all_travel else slice(None))
        if self.cfg.adaptive.enabled and any_travel:
            avr, sd, _ = kernels.neighbour_distance_stats(view.owner, dist, n)
            alpha, beta = update_ratios(
                avr, sd, self.alpha_ratio, self.beta_ratio, self.cfg.adaptive, rd, rc)
            # Table III adapts alpha only; beta_G/beta_T belongs to robots with a guidance force; a robot
            # still initialising adapts neither.
            keep_beta = self.is_follower | ~travelling
            self.alpha_ratio = alpha if all_travel else np.where(travelling, alpha, self.alpha_ratio)
            self.beta_ratio = np.where(keep_beta, self.beta_ratio, beta) if keep_beta.any() else beta
        alpha_a, alpha_r = weights_from_ratio(self.alpha_ratio)
        f_t = topology_force(sum_a, sum_r, alpha_a, alpha_r)

        f_g = np.zeros((n, 3))
        f_rs = f_t.copy()
        newly = np.zeros(0, dtype=np.int64)
        if any_travel:
            knows = self.knows_path & travelling
            know: slice | IntArray = slice(None) if knows.all() else np.flatnonzero(knows)
            self.next_waypoint[know] = advance_waypoints(
                believed[know], self.next_waypoint[know], wp, rule=m.waypoint_rule,
                radius_m=m.waypoint_radius_m)
            newly = self._arrivals(believed, view, dist, active & travelling)
            nxt = self.next_waypoint[guided]
            if m.lateral_gain >= 1.0:
                f_g[guided] = guidance_force(believed[guided], wp.take(nxt, axis=0), m.guidance_cap_m)
            else:
                f_g[guided] = lane_guidance_force(believed[guided], wp.take(nxt - 1, axis=0),
                                                  wp.take(nxt, axis=0), m.lateral_gain,
                                                  m.guidance_cap_m)
            self._bound_ratios()
            self._scale_guidance(f_g, view)
            beta_g, beta_t = weights_from_ratio(self.beta_ratio[guided])
            f_rs[guided] = resultant_force(f_g[guided], f_t[guided], beta_g, beta_t)
            self._lost_guidance(believed, view, f_g, f_rs, f_t, travelling)
        vel = velocity_from_force(f_rs, m.v_max_mps, m.force_scale_m)
        if self.cfg.swarm.dimensions == 2:
            vel[:, 2] = 0.0
        vel[self.arrived | ~active] = 0.0
        return ControlOutput(vel, f_g, f_t, f_rs, newly)

    # Hooks for the leader/follower rules beyond the paper (control.follower); none in Table II.
    def _bound_ratios(self) -> None:
        """Hold the adapted ratios, in place, within a subclass's own bounds before eq. (5) weighs F_G
        against F_T."""

    def _scale_guidance(self, f_g: FloatArray, view: TableView) -> None:
        """Scale rows of F_G in place before eq. (5)."""

    def _lost_guidance(self, believed: FloatArray, view: TableView, f_g: FloatArray, f_rs: FloatArray,
                       f_t: FloatArray, travelling: BoolArray) -> None:
        """Give robots without a guidance force one in place (rows of F_G and F_RS)."""

    def _arrivals(self, believed: FloatArray, view: TableView, dist: FloatArray,
                  active: BoolArray) -> IntArray:
        moving = active & ~self.arrived
        newly = np.flatnonzero(moving & (self._at_destination(believed)
                                         | self._near_arrived(view, dist)))
        self.arrived[newly] = True
        return newly

    def _at_destination(self, believed: FloatArray) -> BoolArray:
        """Stopping rule 1, for robots that know the path: on the last leg and at (or past) T.
        Followers do not use it: only robots with a guidance force can tell they are at T."""
        last = self.path.n_waypoints - 1
        on_last_leg = self.next_waypoint == last
        off_t = believed - self.path.destination
        to_t = np.sqrt(np.einsum("ij,ij->i", off_t, off_t))
        radius = self.cfg.motion.arrival_radius_m
        at_t = to_t <= radius
        if self.cfg.motion.waypoint_rule is WaypointRule.PASSED:
            # As for every other waypoint: reaching the plane through T across the last leg counts,
            # so the front of a wide swarm does not stall abreast of T while nobody can reach T itself.
            if self._last_leg is None:  # the path never changes: its last leg once, not every round
                seg = self.path.destination - self.path.waypoints[-2]
                self._last_leg = (seg, float(np.linalg.norm(seg)))
            seg, seg_len = self._last_leg
            at_t |= off_t @ seg >= -radius * seg_len
        return at_t & on_last_leg & ~self.is_follower

    def _near_arrived(self, view: TableView, dist: FloatArray) -> BoolArray:
        """Stopping rule 2: the own table holds an arrived neighbour within ``stop_distance_m``."""
        # Arrived robots only ever stand around T, so hearing one close by means "I am there too",
        # whatever intermediate waypoint a crowd kept this robot from passing. A follower closes on an
        # arrived neighbour by the spring alone, whose pull vanishes at Rd: it would approach Rd for ever
        # and never be within it. So a follower stops within Th1 beyond ``stop_distance_m`` — Table
        # II's own tolerance for "at the desired distance".
        limit: float | FloatArray = self.stop_distance_m
        if self.cfg.motion.stop_slack == "all":
            # Every robot gets the same slack (the fidelity profile): a leaderless robot also closes on
            # arrived neighbours by springs that vanish at Rd, and without it one in ~200 runs settled
            # just beyond Rd short of T for ever (docs/paper-notes.md, "Stopping").
            limit = limit + self.cfg.adaptive.th1_m
        elif self.is_follower.any():
            limit = limit + np.where(self.is_follower[view.owner], self.cfg.adaptive.th1_m, 0.0)
        near_arrived = np.zeros(self.n, dtype=bool)
        close = view.arrived & (dist <= limit)
        near_arrived[view.owner[close]] = True
        return near_arrived


# The paper's controller, registered as a plug-in's would be (netswarm.plugins). The run wires its
# Table III and Table IV variants (control.follower) itself, from the leader and obstacles tables.
CONTROLLERS.register(Plugin(PaperControl, lambda cfg, ctx: LeaderlessController(ctx.scenario, ctx.path)),
                     origin="netswarm")
