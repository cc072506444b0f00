"""The preplanned path P = <P_1, ..., P_K> of paper §II, in 3-D.

The paper evaluates three path kinds of fixed total length 10 km (§IV-C.1): a straight line, one cycle of
a sine curve with amplitude 1500 m, and a circle. Each is generated here as a dense curve of the exact
total length and then sampled into waypoints every ``waypoint_spacing_m`` of arc length; the first
waypoint is the source S and the last the destination T. A ``polyline`` path takes its waypoints as
given. All functions are pure numpy.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Protocol

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

__all__ = ["Legs", "Path", "PathSpec", "arc_length", "build_path", "progress_m", "resample"]


class PathSpec(Protocol):
    """What :func:`build_path` reads: the fields of ``netswarm.config.PathConfig`` (geometry takes plain
    values and never imports the scenario schema)."""

    @property
    def kind(self) -> str: ...
    @property
    def length_m(self) -> float: ...
    @property
    def amplitude_m(self) -> float: ...
    @property
    def source(self) -> tuple[float, float, float]: ...
    @property
    def direction(self) -> tuple[float, float, float]: ...
    @property
    def waypoints(self) -> tuple[tuple[float, float, float], ...]: ...
    @property
    def waypoint_spacing_m(self) -> float: ...
    @property
    def arc_deg(self) -> float: ...

FloatArray = NDArray[np.float64]

_DENSE_POINTS = 20_001


@dataclass(frozen=True)
class Path:
    """Waypoints (K, 3) plus the true length of the curve they sample."""

    waypoints: FloatArray
    length_m: float

    @property
    def source(self) -> FloatArray:
        return self.waypoints[0]

    @property
    def destination(self) -> FloatArray:
        return self.waypoints[-1]

    @property
    def n_waypoints(self) -> int:
        return int(self.waypoints.shape[0])

    @cached_property
    def legs(self) -> Legs:
        """The polyline's segments, for :func:`progress_m` (computed once per path)."""
        return Legs.of(self)


@dataclass(frozen=True)
class Legs:
    """The waypoint polyline's K - 1 segments as :func:`progress_m` uses them. A path is fixed for a run
    while progress is taken every control round (the leader-front metric, until the leader is at the
    front: all run long in an egalitarian Fig. 9 run); computing these once takes a sixth off each call
    (152-160 -> 124-136 us at N = 30 on the sine path)."""

    start_point: FloatArray  # (K-1, 3) each segment's first waypoint
    seg: FloatArray          # (K-1, 3) each segment's vector
    seg_len: FloatArray      # (K-1,)
    len2: FloatArray         # (K-1,) squared length, floored so a repeated waypoint divides safely
    start_m: FloatArray      # (K-1,) arc length at each segment's start
    end_m: FloatArray        # (K-1,) arc length at its end
    half_m: float            # half the polyline's length: the hint's search radius
    scale: float             # polyline length -> the curve's true length

    @classmethod
    def of(cls, path: Path) -> Legs:
        wp = path.waypoints
        seg = np.diff(wp, axis=0)
        seg_len = np.sqrt(np.einsum("ij,ij->i", seg, seg))
        start = np.concatenate(([0.0], np.cumsum(seg_len)[:-1]))
        total = float(seg_len.sum())
        return cls(start_point=wp[:-1], seg=seg, seg_len=seg_len, len2=np.maximum(seg_len, 1e-12) ** 2,
                   start_m=start, end_m=start + seg_len, half_m=total / 2,
                   scale=path.length_m / max(total, 1e-12))


def arc_length(points: FloatArray) -> float:
    """Length of the polyline through ``points`` (M, 3)."""
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def progress_m(path: Path, points: FloatArray, hint_m: FloatArray | None = None) -> FloatArray:
    """How far along P each of ``points`` (M, 3) is: the arc length, from S, of its nearest point on the
    waypoint polyline, scaled to the curve's true length (so T is at ``path.length_m``).

    ``hint_m`` (M,), a rough progress per point (the previous value, or the distance travelled), keeps
    the search to the half of the path around it: on a closed circle S and T coincide, and a point there
    is at 0 or at the full length depending on where it came from.
    """
    legs = path.legs
    m, k = points.shape[0], legs.seg.shape[0]
    if m * k > _PROGRESS_CHUNK:
        # Thousands of robots on a long path: a few points at a time keeps the (M, K-1, 3) temporaries
        # small (each point's answer is its own, so chunks change nothing).
        step = max(1, _PROGRESS_CHUNK // max(k, 1))
        return np.concatenate([
            progress_m(path, points[i:i + step], None if hint_m is None else hint_m[i:i + step])
            for i in range(0, m, step)])
    rel = points[:, None, :] - legs.start_point[None, :, :]       # (M, K-1, 3)
    t = np.clip(np.einsum("mkj,kj->mk", rel, legs.seg) / legs.len2, 0.0, 1.0)
    off = rel - t[:, :, None] * legs.seg[None, :, :]
    d2 = np.einsum("mkj,mkj->mk", off, off)
    s = legs.start_m[None, :] + t * legs.seg_len[None, :]
    if hint_m is not None:
        # Segments wholly more than half the path away from the hint are not candidates.
        far = (legs.start_m[None, :] > hint_m[:, None] + legs.half_m) | \
              (legs.end_m[None, :] < hint_m[:, None] - legs.half_m)
        # A hint more than half the path beyond its end (a distance travelled with long detours round
        # obstacles: issue #13, 4 km travelled on a 2.6 km path) rules out every segment; such a point
        # is searched on the whole path, not put on the first segment.
        far &= ~far.all(axis=1, keepdims=True)
        d2 = np.where(far, np.inf, d2)
    best = np.argmin(d2, axis=1)
    along = s[np.arange(points.shape[0]), best]
    return along * legs.scale


_PROGRESS_CHUNK = 8_192
"""Point-segment pairs :func:`progress_m` works on at once. Small, so its (M, K-1, 3) temporaries stay in
the cache: on a 50 km path (250 legs), 10,000 points took 0.29 s in chunks of 262,144 pairs and 0.11 s in
chunks of 8,192 (4,096: 0.12 s; 100,000 points 1.6 -> 1.0 s); each point's answer is its own."""


def resample(points: FloatArray, spacing_m: float) -> FloatArray:
    """Points every ``spacing_m`` of arc length along a dense polyline, always keeping both ends."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.concatenate(([0.0], np.cumsum(seg)))
    total = s[-1]
    n = max(1, int(np.ceil(total / spacing_m - 1e-9)))
    targets = np.linspace(0.0, total, n + 1)
    return np.stack([np.interp(targets, s, points[:, k]) for k in range(3)], axis=1)


def _frame(direction: tuple[float, float, float]) -> tuple[FloatArray, FloatArray]:
    """Unit axis along ``direction`` and a unit lateral axis perpendicular to it.

    The lateral axis lies in the horizontal plane when possible, so a sine in 2-D stays in z = 0.
    """
    u = np.asarray(direction, dtype=float)
    u = u / np.linalg.norm(u)
    up = np.array([0.0, 0.0, 1.0])
    lat = np.cross(up, u)
    if np.linalg.norm(lat) < 1e-9:  # axis is vertical: pick x as lateral
        lat = np.array([1.0, 0.0, 0.0])
    return u, lat / np.linalg.norm(lat)


def _sine_cycle_length(wavelength: float, amplitude: float) -> float:
    x = np.linspace(0.0, wavelength, _DENSE_POINTS)
    y = amplitude * np.sin(2.0 * np.pi * x / wavelength)
    return float(np.hypot(np.diff(x), np.diff(y)).sum())


def _dense_curve(cfg: PathSpec) -> FloatArray:
    src = np.asarray(cfg.source, dtype=float)
    axis, lat = _frame(cfg.direction)
    if cfg.kind == "line":
        t = np.linspace(0.0, cfg.length_m, 2)
        return src + t[:, None] * axis
    if cfg.kind == "sine":
        if cfg.amplitude_m == 0.0:
            t = np.linspace(0.0, cfg.length_m, 2)
            return src + t[:, None] * axis
        # One full cycle whose arc length equals length_m: solve for the wavelength.
        wavelength = brentq(lambda w: _sine_cycle_length(w, cfg.amplitude_m) - cfg.length_m,
                            1e-6 * cfg.length_m, cfg.length_m)
        x = np.linspace(0.0, wavelength, _DENSE_POINTS)
        y = cfg.amplitude_m * np.sin(2.0 * np.pi * x / wavelength)
        return src + x[:, None] * axis + y[:, None] * lat
    if cfg.kind == "circle":
        # An arc of arc_deg degrees and arc length length_m through the source, centred to the lateral
        # side, leaving the source along ``direction``; at 360 the swarm goes round and back to S.
        sweep = np.deg2rad(cfg.arc_deg)
        r = cfg.length_m / sweep
        centre = src + r * lat
        phi = np.linspace(0.0, sweep, _DENSE_POINTS)
        return centre - r * np.cos(phi)[:, None] * lat + r * np.sin(phi)[:, None] * axis
    raise ValueError(f"path.kind: no dense curve for {cfg.kind}")


def build_path(cfg: PathSpec) -> Path:
    """The waypoint sequence for a validated path configuration."""
    if cfg.kind == "polyline":
        pts = np.asarray(cfg.waypoints, dtype=float)
        return Path(waypoints=pts, length_m=arc_length(pts))
    dense = _dense_curve(cfg)
    length = arc_length(dense)
    return Path(waypoints=resample(dense, cfg.waypoint_spacing_m), length_m=length)
