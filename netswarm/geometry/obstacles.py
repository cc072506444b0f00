"""Obstacles of paper §III-C in 3-D: exact signed distance, surface normal and segment hits.

The paper's robots "detect and sense real-world obstacles" within a detection range D (§III-C); a
follower resolves its resultant force against the obstacle surface (Fig. 3(a)) and the leader walks the
boundary from a hit point U to a point V on the segment P_i P_{i+1} (Fig. 3(b), Algorithm 4.1). Both need,
for a robot's position, the distance to the obstacle and the surface's outward normal; the leader also
needs to know whether a straight segment crosses an obstacle. Its simulations use "a circle with diameter
600 m" (Table V), here a vertical cylinder, with the efficiency of eqs. (10)-(11).

Shapes (all closed sets; a point on the surface is *not* inside):

* :class:`Sphere` — centre and radius.
* :class:`Cylinder` — vertical axis through ``centre`` (x, y); infinite by default (the paper's 2-D circle
  in any altitude), or capped to ``[z_min_m, z_max_m]`` (flat end caps).
* :class:`Box` — centre, half extents along its own axes, rotated by ``yaw_rad`` about z.

For every shape ``query(points)`` gives the *exact* signed distance (negative inside, so it is
1-Lipschitz) and the outward unit normal at the nearest surface point (for an inside point: of the
nearest face), vectorised over rows of ``points`` (N, 3). ``points - distance * normal`` is the nearest
surface point. Where the nearest point is not unique (a sphere's centre) a fixed axis is returned, so the
result is always a unit vector. ``line_interval`` gives the parameter interval of a line inside the shape,
from which :func:`segment_entry` finds where a segment first touches an obstacle.

The efficiency helpers at the end are eqs. (10)-(11) for a circular obstacle. Everything here is pure numpy.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "Box",
    "Cylinder",
    "HasShape",
    "NearestObstacle",
    "Obstacles",
    "Shape",
    "Sphere",
    "bypass_angle_rad",
    "circle_bypass_length_m",
    "obstacle_avoidance_efficiency",
    "obstacles_from_config",
    "segment_entry",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

_X = np.array([1.0, 0.0, 0.0])
_AT_AXIS_M = 1e-9
"""Closer than this to a sphere's centre or a cylinder's axis the direction away from it is rounding noise
(its squared length can be subnormal, so the normalised vector is not unit): take the fixed normal ``_X``."""


def _rows(points: FloatArray) -> FloatArray:
    return np.atleast_2d(np.asarray(points, dtype=float))


def _norm(v: FloatArray) -> FloatArray:
    return np.sqrt(np.einsum("ij,ij->i", v, v))


def _slab(origin: FloatArray, direction: FloatArray, low: float,
          high: float) -> tuple[FloatArray, FloatArray]:
    """Parameters t where ``low <= origin + t * direction <= high`` (one axis, vectorised)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t0 = (low - origin) / direction
        t1 = (high - origin) / direction
    lo, hi = np.minimum(t0, t1), np.maximum(t0, t1)
    # A line parallel to the slab is inside it everywhere or nowhere.
    still = direction == 0.0
    inside = (origin >= low) & (origin <= high)
    lo = np.where(still, np.where(inside, -np.inf, np.inf), lo)
    hi = np.where(still, np.where(inside, np.inf, -np.inf), hi)
    return lo, hi


def _quadratic_interval(a: FloatArray, b: FloatArray, c: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Parameters t where ``a t^2 + b t + c <= 0`` with a >= 0 (a disc or ball crossed by a line)."""
    disc = b * b - 4.0 * a * c
    root = np.sqrt(np.maximum(disc, 0.0))
    moving = a > 0.0
    safe_a = np.where(moving, a, 1.0)
    lo = np.where(moving & (disc >= 0.0), (-b - root) / (2.0 * safe_a), np.inf)
    hi = np.where(moving & (disc >= 0.0), (-b + root) / (2.0 * safe_a), -np.inf)
    # A line that does not move in these coordinates is inside for all t or never.
    lo = np.where(moving, lo, np.where(c <= 0.0, -np.inf, np.inf))
    hi = np.where(moving, hi, np.where(c <= 0.0, np.inf, -np.inf))
    return lo, hi


# Shapes and results hold numpy arrays: a generated __eq__ would compare them element-wise and fail,
# so they compare by identity (eq=False).
@dataclass(frozen=True, eq=False)
class Sphere:
    centre: FloatArray
    radius_m: float

    def query(self, points: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(signed distance (N,), outward unit normal (N, 3))."""
        v = _rows(points) - self.centre
        r = _norm(v)
        away = r > _AT_AXIS_M
        normal = np.where(away[:, None], v / np.where(away, r, 1.0)[:, None], _X)
        return r - self.radius_m, normal

    def line_interval(self, origin: FloatArray, direction: FloatArray) -> tuple[FloatArray, FloatArray]:
        v = origin - self.centre
        a = np.einsum("ij,ij->i", direction, direction)
        b = 2.0 * np.einsum("ij,ij->i", v, direction)
        c = np.einsum("ij,ij->i", v, v) - self.radius_m**2
        return _quadratic_interval(a, b, c)


@dataclass(frozen=True, eq=False)
class Cylinder:
    """A vertical cylinder; ``z_min_m = -inf, z_max_m = inf`` (the default) is the paper's circle."""

    centre: FloatArray
    radius_m: float
    z_min_m: float = -math.inf
    z_max_m: float = math.inf

    def query(self, points: FloatArray) -> tuple[FloatArray, FloatArray]:
        p = _rows(points)
        dxy = p[:, :2] - self.centre[:2]
        rho = np.sqrt(np.einsum("ij,ij->i", dxy, dxy))
        radial = np.zeros_like(p)
        away = rho > _AT_AXIS_M
        radial[:, :2] = np.where(away[:, None], dxy / np.where(away, rho, 1.0)[:, None], _X[:2])
        d_r = rho - self.radius_m
        below, above = self.z_min_m - p[:, 2], p[:, 2] - self.z_max_m
        d_z = np.maximum(below, above)  # -inf for an infinite cylinder: the caps never matter
        cap = np.zeros_like(p)
        cap[:, 2] = np.where(above > below, 1.0, -1.0)
        out_r, out_z = np.maximum(d_r, 0.0), np.maximum(d_z, 0.0)
        outside = (d_r > 0.0) | (d_z > 0.0)
        dist = np.where(outside, np.hypot(out_r, out_z), np.maximum(d_r, d_z))
        safe = np.where(outside, dist, 1.0)[:, None]
        n_out = (out_r[:, None] * radial + out_z[:, None] * cap) / safe
        # Inside, the nearest surface is the side wall or a cap, whichever is closer.
        n_in = np.where((d_r >= d_z)[:, None], radial, cap)
        return dist, np.where(outside[:, None], n_out, n_in)

    def line_interval(self, origin: FloatArray, direction: FloatArray) -> tuple[FloatArray, FloatArray]:
        v = origin[:, :2] - self.centre[:2]
        d = direction[:, :2]
        lo, hi = _quadratic_interval(np.einsum("ij,ij->i", d, d), 2.0 * np.einsum("ij,ij->i", v, d),
                                     np.einsum("ij,ij->i", v, v) - self.radius_m**2)
        z_lo, z_hi = _slab(origin[:, 2], direction[:, 2], self.z_min_m, self.z_max_m)
        return np.maximum(lo, z_lo), np.minimum(hi, z_hi)


@dataclass(frozen=True, eq=False)
class Box:
    """A box of half extents ``half_m`` along its own axes, turned by ``yaw_rad`` about the vertical."""

    centre: FloatArray
    half_m: FloatArray
    yaw_rad: float = 0.0
    # Columns are the box's axes in world coordinates.
    _axes: FloatArray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        c, s = math.cos(self.yaw_rad), math.sin(self.yaw_rad)
        object.__setattr__(self, "_axes", np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]))

    def _local(self, points: FloatArray) -> FloatArray:
        return (_rows(points) - self.centre) @ self._axes

    def query(self, points: FloatArray) -> tuple[FloatArray, FloatArray]:
        p = self._local(points)
        sign = np.where(p >= 0.0, 1.0, -1.0)
        q = np.abs(p) - self.half_m
        out = np.maximum(q, 0.0)
        out_len = _norm(out)
        outside = out_len > 0.0
        inner = q.max(axis=1)
        dist = np.where(outside, out_len, inner)
        n_out = sign * out / np.where(outside, out_len, 1.0)[:, None]
        # Inside, the nearest face is the one whose slab the point is closest to leaving.
        n_in = np.zeros_like(p)
        face = q.argmax(axis=1)
        rows = np.arange(p.shape[0])
        n_in[rows, face] = sign[rows, face]
        normal = np.where(outside[:, None], n_out, n_in)
        return dist, normal @ self._axes.T

    def line_interval(self, origin: FloatArray, direction: FloatArray) -> tuple[FloatArray, FloatArray]:
        o = (origin - self.centre) @ self._axes
        d = direction @ self._axes
        lo = np.full(o.shape[0], -np.inf)
        hi = np.full(o.shape[0], np.inf)
        for k in range(3):
            a, b = _slab(o[:, k], d[:, k], -float(self.half_m[k]), float(self.half_m[k]))
            lo, hi = np.maximum(lo, a), np.minimum(hi, b)
        return lo, hi


Shape = Sphere | Cylinder | Box


def segment_entry(shape: Shape, start: FloatArray, end: FloatArray) -> FloatArray:
    """Per segment start -> end (rows), the first parameter t in [0, 1] on the shape; NaN if none.

    A segment starting inside (or on) the shape enters it at t = 0; touching the surface counts.
    """
    a, b = _rows(start), _rows(end)
    lo, hi = shape.line_interval(a, b - a)
    hit = (lo <= hi) & (hi >= 0.0) & (lo <= 1.0)
    return np.where(hit, np.maximum(lo, 0.0), np.nan)


@dataclass(frozen=True, eq=False)
class NearestObstacle:
    """Per query point: the nearest obstacle's index (-1 if there are none), signed distance, normal."""

    index: IntArray
    distance_m: FloatArray
    normal: FloatArray


@dataclass(frozen=True, eq=False)
class SegmentHit:
    """Per segment: the first obstacle it touches (-1: none), the parameter t and the point (NaN: none)."""

    index: IntArray
    t: FloatArray
    point: FloatArray

    @property
    def hit(self) -> BoolArray:
        return self.index >= 0


@dataclass(frozen=True, eq=False)
class Obstacles:
    """The obstacles of a scenario, indexed 0..K-1 in configuration order."""

    shapes: tuple[Shape, ...] = ()

    def __len__(self) -> int:
        return len(self.shapes)

    def query_all(self, points: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Signed distance (N, K) and outward normal (N, K, 3) of every point to every obstacle."""
        p = _rows(points)
        dist = np.empty((p.shape[0], len(self.shapes)))
        normal = np.empty((p.shape[0], len(self.shapes), 3))
        for k, shape in enumerate(self.shapes):
            dist[:, k], normal[:, k] = shape.query(p)
        return dist, normal

    def nearest(self, points: FloatArray) -> NearestObstacle:
        p = _rows(points)
        n = p.shape[0]
        if not self.shapes:
            return NearestObstacle(np.full(n, -1, dtype=np.int64), np.full(n, np.inf), np.zeros((n, 3)))
        dist, normal = self.query_all(p)
        idx = dist.argmin(axis=1)
        rows = np.arange(n)
        return NearestObstacle(idx.astype(np.int64), dist[rows, idx], normal[rows, idx])


# --------------------------------------------------------------------------------------------- config
class HasShape(Protocol):
    """An obstacle table (``netswarm.config.obstacles``) that knows its geometric shape."""

    def shape(self) -> Shape: ...


def obstacles_from_config(configs: Iterable[HasShape]) -> Obstacles:
    """The obstacle set of a scenario's validated ``obstacles.shapes``."""
    return Obstacles(tuple(c.shape() for c in configs))


# --------------------------------------------------------------------------------------------- eqs. (10)-(11)
def bypass_angle_rad(centre: FloatArray, u: FloatArray, v: FloatArray, *,
                     counterclockwise: bool | None = None) -> float:
    """The angle theta between U and V seen from a circular obstacle's centre, in the horizontal plane.

    ``None``: the smaller angle, in [0, pi]. ``True``/``False``: the angle swept going from U to V
    counterclockwise/clockwise seen from +z, in [0, 2 pi) — the left-hand rule (obstacle on the robot's
    left) goes counterclockwise, the right-hand rule clockwise.
    """
    a = np.asarray(u, dtype=float)[:2] - np.asarray(centre, dtype=float)[:2]
    b = np.asarray(v, dtype=float)[:2] - np.asarray(centre, dtype=float)[:2]
    ccw = math.atan2(a[0] * b[1] - a[1] * b[0], float(a @ b)) % (2.0 * math.pi)
    if counterclockwise is None:
        return min(ccw, 2.0 * math.pi - ccw)
    return ccw if counterclockwise else (2.0 * math.pi - ccw) % (2.0 * math.pi)


def circle_bypass_length_m(radius_m: float, detection_range_m: float, theta_rad: float) -> float:
    """L_opt of eq. (11): the arc of angle theta on the circle of radius R_obs + D."""
    return theta_rad * (radius_m + detection_range_m)


def obstacle_avoidance_efficiency(radius_m: float, detection_range_m: float, theta_rad: float,
                                  travel_m: float) -> float:
    """E_oa = L_opt / L (eqs. 10-11): L_opt = theta (R_obs + D), L the mean distance travelled while
    bypassing. Not clipped to 1: a robot cutting inside the offset circle can travel less than L_opt."""
    if travel_m <= 0.0:
        raise ValueError(f"travel_m: must be > 0, got {travel_m}")
    return circle_bypass_length_m(radius_m, detection_range_m, theta_rad) / travel_m
