"""Olfati-Saber's flocking (IEEE TAC 51(3), 2006, Algorithm 2) as a netswarm controller.

Each robot i is a double integrator, q_i' = p_i, p_i' = u_i, with

    u_i = c_alpha1 * sum_j phi_alpha(||q_j - q_i||_sigma) n_ij       (gradient: the alpha-lattice)
        + c_alpha2 * sum_j a_ij(q) (p_j - p_i)                       (velocity consensus)
        - c_gamma1 * sigma_1(q_i - q_r) - c_gamma2 * (p_i - p_r)      (navigational feedback, gamma-agent)

over the neighbours j in robot i's *own table* (positions and velocities its neighbours' HELLOs
advertised, as netswarm hands them to every controller), with the paper's functions: the sigma-norm
||z||_sigma = (sqrt(1 + eps ||z||^2) - 1) / eps, n_ij = (q_j - q_i) / sqrt(1 + eps ||q_j - q_i||^2), the
bump rho_h, a_ij = rho_h(||q_j - q_i||_sigma / r_alpha), phi_alpha(z) = rho_h(z / r_alpha) phi(z - d_alpha),
phi(z) = ((a + b) sigma_1(z + c) + a - b) / 2, c = |a - b| / sqrt(4 a b), sigma_1(z) = z / sqrt(1 + z^2).

The gamma-agent is each robot's own: q_r is its next waypoint of the preplanned path P (advanced by
netswarm's waypoint rule, which every robot can apply to its own GPS fix), and p_r is ``speed_mps`` along
the current leg of P — the same for every robot on that leg, so the lattice moves as a block instead of
every robot converging on one waypoint and the swarm stringing out along P. On the last leg p_r points
at T and tapers within d of it, so that nobody overshoots T for ever. So, like the paper's leaderless
swarm, every robot knows P and nobody leads.

Units. Olfati-Saber's simulations use d = 7, r = 1.2 d, eps = 0.1, a = b = 5, h = 0.2. The algorithm is
not scale-free (the sigma-norm and phi bend at fixed lengths), so lengths are mapped into those units
(``d_m`` -> 7) and time into units of ``time_unit_s`` seconds, and the acceleration mapped back: the flock
keeps the published shape at any spacing. The time unit matters because netswarm integrates at the
control period (0.5 s), not at Olfati-Saber's small steps: the lattice's natural frequency, about
9 rad per time unit with a handful of neighbours, must stay well below 1 / control period, or the
explicit update rings. 10 s per unit puts it near 0.9 rad/s. During initialisation only the alpha terms
act, plus damping (``-c_gamma2 p_i``).

Stopping is the paper's two rules (a flock has no rule of its own for a destination): a robot on its
last leg stops within ``motion.arrival_radius_m`` of T, and any robot stops within ``stop_factor`` d of a
neighbour whose HELLO says it has arrived ("the network iteratively stops around the destination"; only
arrived robots stand near T). Velocity is capped at ``motion.v_max_mps``.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from numpy.typing import NDArray
from pydantic import Field

from netswarm.control.contract import ControllerContext
from netswarm.control.forces import sum_by_owner
from netswarm.control.motion import ControlOutput, advance_waypoints
from netswarm.plugins import Plugin
from netswarm.protocol.neighbours import TableView
from netswarm.schema import Float, PluginConfig, PositiveFloat

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

# Olfati-Saber's simulation units: the lattice spacing d maps to this many units.
D_UNITS = 7.0


class OlfatiSaber(PluginConfig):
    """``motion.controller = { kind = "olfati_saber" }``; lengths default to the scenario's Rd and Rc."""

    kind: Literal["olfati_saber"] = "olfati_saber"
    d_m: PositiveFloat | None = None  # lattice spacing (default motion.desired_distance_m)
    r_m: PositiveFloat | None = None  # interaction range (default min(1.2 d, radio.range_m))
    epsilon: PositiveFloat = 0.1
    a: PositiveFloat = 5.0
    b: PositiveFloat = 5.0
    h: Float = Field(default=0.2, gt=0.0, lt=1.0)
    c_alpha1: PositiveFloat = 1.0
    c_alpha2: PositiveFloat = 4.0  # tuned on Fig. 4 seeds 1-3 (README.md here)
    c_gamma1: PositiveFloat = 0.5
    c_gamma2: PositiveFloat = 2.0 * math.sqrt(0.5)
    speed_mps: PositiveFloat = 15.0  # the gamma-agent's speed along P
    time_unit_s: PositiveFloat = 10.0  # seconds per time unit of Olfati-Saber's simulations
    stop_factor: PositiveFloat = 1.2  # stop within this many d of an arrived neighbour (last leg)


def sigma_norm(z: FloatArray, eps: float) -> FloatArray:
    """||z||_sigma of each row of ``z`` (or of scalars, for ``z`` of norms)."""
    sq = np.einsum("ij,ij->i", z, z) if z.ndim == 2 else z * z
    return (np.sqrt(1.0 + eps * sq) - 1.0) / eps


def bump(z: FloatArray, h: float) -> FloatArray:
    """rho_h: 1 below h, a cosine down to 0 at 1, 0 beyond."""
    out = np.where(z < h, 1.0, 0.5 * (1.0 + np.cos(np.pi * (z - h) / (1.0 - h))))
    return np.where(z > 1.0, 0.0, out)


def sigma_1(z: FloatArray) -> FloatArray:
    """z / sqrt(1 + ||z||^2), row-wise for vectors."""
    if z.ndim == 2:
        return z / np.sqrt(1.0 + np.einsum("ij,ij->i", z, z))[:, None]
    return z / np.sqrt(1.0 + z * z)


def phi_alpha(z_sigma: FloatArray, r_alpha: float, d_alpha: float, cfg: OlfatiSaber) -> FloatArray:
    """The pairwise action function: attraction beyond d, repulsion within, nothing beyond r."""
    a, b = cfg.a, cfg.b
    c = abs(a - b) / math.sqrt(4.0 * a * b)
    zz = z_sigma - d_alpha
    phi = 0.5 * ((a + b) * sigma_1(zz + c) + (a - b))
    return bump(z_sigma / r_alpha, cfg.h) * phi


class OlfatiSaberController:
    """Algorithm 2 for every robot at once, from its own table; keeps its own velocity state."""

    def __init__(self, cfg: OlfatiSaber, ctx: ControllerContext) -> None:
        sc = ctx.scenario
        n = sc.swarm.n_robots
        self.cfg, self.sc, self.path = cfg, sc, ctx.path
        d = cfg.d_m if cfg.d_m is not None else sc.motion.desired_distance_m
        r = cfg.r_m if cfg.r_m is not None else min(1.2 * d, sc.radio.range_m)
        self.scale = D_UNITS / d  # metres -> Olfati-Saber's length units
        self.tau = cfg.time_unit_s  # seconds per time unit
        self.d_m = d
        self.d_alpha = float(sigma_norm(np.array([D_UNITS]), cfg.epsilon)[0])
        self.r_alpha = float(sigma_norm(np.array([r * self.scale]), cfg.epsilon)[0])
        self.dt = sc.motion.control_period_s / self.tau  # the control period in time units
        self.arrived = np.zeros(n, dtype=bool)
        self.next_waypoint = np.ones(n, dtype=np.int64) if ctx.path.n_waypoints > 1 else np.zeros(n, np.int64)
        self.alpha_ratio = np.ones(n)  # no alpha/beta weights: the log shows ones
        self.beta_ratio = np.ones(n)
        self._vel = np.zeros((n, 3))

    def step(self, believed: FloatArray, view: TableView, *, travelling: bool | BoolArray,
             active: BoolArray) -> ControlOutput:
        cfg, n, k = self.cfg, self.arrived.shape[0], self.scale
        kv = k * self.tau  # m/s -> length units per time unit
        moving = np.broadcast_to(np.asarray(travelling, dtype=bool), (n,))
        q, p = believed * k, self._vel * kv
        # alpha terms, per table row (robot view.owner[j] hearing view.neighbour[j]).
        diff = view.position * k - q[view.owner]
        z = sigma_norm(diff, cfg.epsilon)
        n_ij = diff / np.sqrt(1.0 + cfg.epsilon * np.einsum("ij,ij->i", diff, diff))[:, None]
        grad = phi_alpha(z, self.r_alpha, self.d_alpha, cfg)[:, None] * n_ij
        a_ij = bump(z / self.r_alpha, cfg.h)[:, None]
        vel_nb = view.velocity * kv if view.velocity.shape[0] == view.size else np.zeros_like(diff)
        consensus = a_ij * (vel_nb - p[view.owner])
        u_alpha = (cfg.c_alpha1 * sum_by_owner(view.owner, grad, n)
                   + cfg.c_alpha2 * sum_by_owner(view.owner, consensus, n))
        # gamma term: each travelling robot's own carrot on P.
        u_gamma = -cfg.c_gamma2 * p  # initialisation: damping only
        newly = np.zeros(0, dtype=np.int64)
        if moving.any():
            wp = self.path.waypoints
            m = self.sc.motion
            go = np.flatnonzero(moving)
            self.next_waypoint[go] = advance_waypoints(believed[go], self.next_waypoint[go], wp,
                                                       rule=m.waypoint_rule, radius_m=m.waypoint_radius_m)
            nxt = self.next_waypoint[go]
            heading = wp[nxt] - wp[np.maximum(nxt - 1, 0)]
            taper = np.ones(go.shape[0])
            final = nxt == self.path.n_waypoints - 1
            to_t = wp[-1] - believed[go[final]]
            gap = np.linalg.norm(to_t, axis=1)
            heading[final] = to_t
            taper[final] = np.minimum(1.0, gap / self.d_m)
            heading /= np.maximum(np.linalg.norm(heading, axis=1), 1e-9)[:, None]
            q_r, p_r = wp[nxt] * k, heading * (taper * cfg.speed_mps * kv)[:, None]
            u_gamma[go] = -cfg.c_gamma1 * sigma_1(q[go] - q_r) - cfg.c_gamma2 * (p[go] - p_r)
            newly = self._arrivals(believed, view, active & moving)
        u = u_alpha + u_gamma
        vel = (p + u * self.dt) / kv
        speed = np.linalg.norm(vel, axis=1)
        cap = self.sc.motion.v_max_mps
        vel *= np.minimum(1.0, cap / np.maximum(speed, 1e-12))[:, None]
        if self.sc.swarm.dimensions == 2:
            vel[:, 2] = 0.0
        vel[self.arrived | ~active] = 0.0
        self._vel = vel
        # For the log: the lattice terms as "topology", the navigation as "guidance" (m/s^2).
        ka = kv / self.tau  # m/s^2 -> length units per time unit squared
        return ControlOutput(vel, u_gamma / ka, u_alpha / ka, u / ka, newly)

    def _arrivals(self, believed: FloatArray, view: TableView, can: BoolArray) -> IntArray:
        last = self.path.n_waypoints - 1
        on_last = self.next_waypoint == last
        to_t = np.linalg.norm(believed - self.path.destination, axis=1)
        at_t = to_t <= self.sc.motion.arrival_radius_m
        dist = np.linalg.norm(view.position - believed[view.owner], axis=1)
        near = np.zeros_like(at_t)
        near[view.owner[view.arrived & (dist <= self.cfg.stop_factor * self.d_m)]] = True
        newly = np.flatnonzero(can & ~self.arrived & ((on_last & at_t) | near))
        self.arrived[newly] = True
        return newly


PLUGIN = Plugin(OlfatiSaber, OlfatiSaberController)
