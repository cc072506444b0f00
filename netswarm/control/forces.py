"""The virtual forces of paper §III, eqs. (1)-(7), as pure numpy functions.

Units: forces are lengths (the paper defines |F_G| and |f_A| as distances), so every force here is in
metres. Edge arrays describe one robot's view of one neighbour: ``own`` is the owner's believed position,
``other`` the position its table holds for the neighbour.

* eq. (1) guidance  F_G = P_{i+1} - C, magnitude the distance to the next waypoint (optionally capped);
* eq. (2) attraction f_A(i,j) toward j when Rd < D <= Rc (and for table entries beyond Rc: they are
  still in N(i)), magnitude D (``paper``) or Rd (D - Rd) / (Rc - Rd) (``spring``);
* eq. (3) repulsion f_R(i,j) away from j, magnitude M/D^2 - M/Rd^2, when 0 < D <= Rd;
* eq. (4) topology  F_T = alpha_A sum f_A + alpha_R sum f_R;  eq. (7) restricts the attraction sum;
* eq. (5) resultant F_RS = beta_G F_G + beta_T F_T;
* eq. (6) speed     v = arctan(|F_RS| / s) * 2/pi * Vmax, with force scale s (s = 1 m is the paper).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from netswarm.config import AttractionLaw

__all__ = [
    "edge_pair_forces",
    "guidance_force",
    "pair_forces",
    "repulsion_floor",
    "resultant_force",
    "speed_from_force",
    "spring_gain_for",
    "sum_by_owner",
    "topology_force",
    "velocity_from_force",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


def guidance_force(position: FloatArray, target: FloatArray, cap_m: float | None = None) -> FloatArray:
    """Eq. (1): the vector from C to P_{i+1}; with ``cap_m`` its magnitude is at most ``cap_m``."""
    return _capped(np.asarray(target - position, dtype=float), cap_m)


def _capped(f: FloatArray, cap_m: float | None) -> FloatArray:
    """``f`` (rows) scaled down to magnitude ``cap_m`` where longer; unchanged elsewhere."""
    if cap_m is None:
        return f
    if f.ndim == 1:
        mag = float(np.sqrt(f @ f))
        return f * (cap_m / mag) if mag > cap_m else f
    mag = np.sqrt(np.einsum("ij,ij->i", f, f))
    # min(1, cap/|f|) is exactly 1 where |f| <= cap, so those rows pass through unchanged.
    scale = np.minimum(1.0, np.divide(cap_m, mag, out=np.ones_like(mag), where=mag > 0.0))
    return f * scale[:, None]


def lane_guidance_force(position: FloatArray, start: FloatArray, target: FloatArray,
                        lateral_gain: float, cap_m: float | None = None) -> FloatArray:
    """Eq. (1) resolved along the segment P_i P_{i+1}: the along-track part of P_{i+1} - C in full, the
    cross-track part scaled by ``lateral_gain`` (1 gives eq. (1) exactly, 0 pure parallel motion).

    Robots abreast of each other then move abreast instead of converging on the same point, which is
    what lets a wide swarm keep its shape through dense waypoints (docs/paper-notes.md, "guidance").
    """
    seg = np.asarray(target - start, dtype=float)
    seg_len = np.sqrt(np.einsum("ij,ij->i", seg, seg))
    u = seg / np.where(seg_len > 0.0, seg_len, 1.0)[:, None]
    to_target = np.asarray(target - position, dtype=float)
    along = np.einsum("ij,ij->i", to_target, u)[:, None] * u
    return _capped(along + lateral_gain * (to_target - along), cap_m)


def pair_forces(own: FloatArray, other: FloatArray, *, desired_m: float, range_m: float,
                repulsion_m3: float, law: AttractionLaw,
                spring_gain: float | None = None) -> tuple[FloatArray, FloatArray]:
    """Eqs. (2)-(3) per edge: (attractive, repulsive) force on the owner, each (E, 3).

    Exactly one of the two is non-zero for an edge (the paper: "only one of these virtual forces acts at
    a given time"); coincident robots (D = 0) exert nothing, since no direction is defined.
    """
    diff = np.asarray(other - own, dtype=float)
    dist = np.sqrt(np.einsum("ij,ij->i", diff, diff))
    return edge_pair_forces(diff, dist, desired_m=desired_m, range_m=range_m, repulsion_m3=repulsion_m3,
                            law=law, spring_gain=spring_gain)


def edge_pair_forces(diff: FloatArray, dist: FloatArray, *, desired_m: float, range_m: float,
                     repulsion_m3: float, law: AttractionLaw,
                     spring_gain: float | None = None) -> tuple[FloatArray, FloatArray]:
    """:func:`pair_forces` for edges whose ``other - own`` (``diff``) and its norms (``dist``) the caller
    already has (the controller computes them once for the forces, Avr/SD and stopping)."""
    safe = np.where(dist > 0.0, dist, 1.0)
    unit = diff / safe[:, None]
    # Closer than a millimetre, the repulsion is held at its 1 mm value: finite, still enormous.
    safe = np.maximum(safe, 1e-3)
    attract = dist > desired_m
    if law is AttractionLaw.PAPER:
        mag_a = np.where(attract, dist, 0.0)
    else:
        # A spring that is zero at Rd; its default gain makes it equal eq. (2)'s magnitude (Rd) at the
        # range limit Rc: as strong as the paper where a link is about to break, continuous at Rd.
        gain = spring_gain_for(desired_m, range_m, spring_gain)
        mag_a = np.where(attract, gain * (dist - desired_m), 0.0)
    repel = (dist > 0.0) & ~attract
    mag_r = np.where(repel, repulsion_m3 / safe**2 - repulsion_floor(desired_m, repulsion_m3), 0.0)
    return unit * mag_a[:, None], -unit * mag_r[:, None]


def spring_gain_for(desired_m: float, range_m: float, spring_gain: float | None) -> float:
    """The spring law's gain: ``spring_gain``, or by default Rd / (Rc - Rd)."""
    return desired_m / max(range_m - desired_m, 1e-9) if spring_gain is None else spring_gain


def repulsion_floor(desired_m: float, repulsion_m3: float) -> float:
    """M / Rd^2: eq. (3)'s offset, which makes the repulsion vanish at Rd."""
    return repulsion_m3 / desired_m**2


def sum_by_owner(owner: IntArray, vectors: FloatArray, n_robots: int) -> FloatArray:
    """Sum per-edge vectors into one vector per robot (robots with no edges get zero)."""
    out = np.empty((n_robots, 3))
    for k in range(3):
        out[:, k] = np.bincount(owner, weights=vectors[:, k], minlength=n_robots)
    return out


def topology_force(sum_attractive: FloatArray, sum_repulsive: FloatArray,
                   alpha_a: FloatArray, alpha_r: FloatArray) -> FloatArray:
    """Eq. (4) (and eq. (7) when the attraction sum was restricted to lower hop indices)."""
    return alpha_a[:, None] * sum_attractive + alpha_r[:, None] * sum_repulsive


def resultant_force(f_g: FloatArray, f_t: FloatArray, beta_g: FloatArray, beta_t: FloatArray) -> FloatArray:
    """Eq. (5)."""
    return beta_g[:, None] * f_g + beta_t[:, None] * f_t


def _speed(mag: FloatArray, v_max_mps: float, force_scale_m: float) -> FloatArray:
    return np.arctan(mag / force_scale_m) * (2.0 / np.pi) * v_max_mps


def speed_from_force(force: FloatArray, v_max_mps: float, force_scale_m: float = 1.0) -> FloatArray:
    """Eq. (6): a speed in [0, Vmax) increasing with |F_RS|."""
    return _speed(np.linalg.norm(force, axis=-1), v_max_mps, force_scale_m)


def velocity_from_force(force: FloatArray, v_max_mps: float, force_scale_m: float = 1.0) -> FloatArray:
    """Move along the direction of F_RS at the speed of eq. (6)."""
    mag = np.sqrt(np.einsum("ij,ij->i", force, force))
    speed = _speed(mag, v_max_mps, force_scale_m)
    scale = np.where(mag > 0.0, speed / np.where(mag > 0.0, mag, 1.0), 0.0)
    return force * scale[:, None]
