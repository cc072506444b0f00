"""Obstacle avoidance of paper §III-C (Fig. 3, Table IV): the followers' virtual support force and the
leader's boundary following, as pure functions.

**Followers (Fig. 3(a), Algorithm 4.2).** A robot within the detection range D of an obstacle resolves its
resultant force F_RS into F_RS^1, along the surface, and F_RS^2, into it; "a virtual support force from
the obstacle ... cancels out F_RS^2", so the robot moves along F_RS^1 at the speed of eq. (6). Here F_RS^2
is the component along the inward normal -n, and only when it points inward: a force already pointing
away from the obstacle is left alone (a support force pushes, it never pulls). With several obstacles
within D the result is the nearest force, in the Euclidean sense, with no component into any of them.

**Leader (Fig. 3(b), Algorithm 4.1).** A Bug-2 style walk ([16]): when an obstacle within D blocks the
way to the next waypoint P_{i+1} (the straight way runs into it, or P_{i+1} lies closer to it than the
walk keeps), the leader records the hit point U and keeps "either the left hand or the right hand" on
the obstacle: it moves along the tangent of the offset surface at ``standoff`` (default D) from the
obstacle until it reaches a point V on P_i P_{i+1} that is further along than U and from which the way on
is clear; there it resumes Table II. If it comes back to U instead, P_{i+1} lies inside the obstacle and
it takes P_{i+2} as its next point, still from P_i. The walk runs in the *following plane* through P_i
spanned by the segment's direction and the surface normal at U — it contains the segment, so V is where
the walk crosses it; it is the horizontal plane in 2-D, head-on and at any vertical wall, and a great
circle on a sphere — or, with ``horizontal``, always in the horizontal plane (through U).

**3-D (issue #13).** Bug-2's guarantees are planar: a walk round an obstacle in the plane must cross
the segment beyond it, and coming back to U proves P_{i+1} inside. In 3-D the walk is one closed curve,
pushed some metres off its plane, and meeting a line or a point is a codimension-2 event. So in 3-D V is
also where the walk crosses the segment's "curtain" (the plane through it spanned by the following
plane's up) within the standoff of it; coming back to U is also crossing the plane through U across the
walk; a return to U skips P_{i+1} only if it really is inside or within the standoff (else: ``loop``);
and a skip or loop turns the plane to the leg that leaves the obstacle. 2-D walks are as before.
:class:`Following` is the per-robot state, :func:`boundary_step` one control round of it
(docs/paper-notes.md, "Obstacles").
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from enum import StrEnum
from typing import ClassVar

import numpy as np
from numpy.typing import NDArray

from netswarm.config.obstacles import FollowPlane, HandRule, ObstaclesConfig, RejoinRule, Sensing
from netswarm.geometry.obstacles import Cylinder, Obstacles, Shape, segment_entry

__all__ = [
    "FREE",
    "BoundaryEvent",
    "BoundaryParams",
    "BoundaryState",
    "BoundaryStep",
    "FollowMode",
    "Following",
    "Free",
    "SupportResult",
    "apply_support_force",
    "boundary_step",
    "cancel_inward",
    "project_to_free_cone",
    "way_blocked",
]

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

_Z = np.array([0.0, 0.0, 1.0])
_X = np.array([1.0, 0.0, 0.0])
# Gains of the corrections that hold the walk at the standoff distance and in its plane; an error of one
# standoff turns the direction by 45 degrees, enough to cancel the outward drift of each straight step.
# How close to U counts as having gone round (``obstacles.loop_radius_m`` unset): a tenth of the standoff,
# well inside the walk's own step (V_max x control period is 10 m against a 250 m standoff).
LOOP_FRACTION = 0.1
_K_RADIAL = 1.0
_K_PLANE = 1.0


# --------------------------------------------------------------------------------------------- followers
def cancel_inward(force: FloatArray, normal: FloatArray, active: BoolArray) -> FloatArray:
    """Fig. 3(a) for one obstacle per robot: remove the component of ``force`` along -``normal``.

    Rows where ``active`` is false pass unchanged. ``normal`` must be unit; on active rows the result
    has ``result . normal = max(force . normal, 0)`` and the same tangential part as ``force``.
    """
    f = np.asarray(force, dtype=float)
    inward = np.minimum(np.einsum("ij,ij->i", f, normal), 0.0)
    return f - np.where(active, inward, 0.0)[:, None] * normal


def project_to_free_cone(force: FloatArray, normals: FloatArray) -> FloatArray:
    """The vector nearest ``force`` (3,) with no component into any obstacle: ``v . n_k >= 0`` for all k.

    Exact: the nearest point of the cone {v : v . n_k >= 0} lies in ``force`` itself, on one face
    (one constraint tight), on an edge (two tight: along n_k x n_l) or at the apex 0.
    """
    f = np.asarray(force, dtype=float)
    n = np.atleast_2d(normals)
    tol = 1e-12 * max(1.0, float(np.sqrt(f @ f)))
    candidates = [f]
    candidates += [f - min(float(f @ nk), 0.0) * nk for nk in n]
    for k in range(n.shape[0]):
        for j in range(k + 1, n.shape[0]):
            edge = np.cross(n[k], n[j])
            length = float(np.sqrt(edge @ edge))
            if length > 1e-9:
                e = edge / length
                candidates.append(float(f @ e) * e)
    best, best_gap = np.zeros(3), float(f @ f)
    for c in candidates:
        gap = float((c - f) @ (c - f))
        if gap < best_gap and bool(np.all(n @ c >= -tol)):
            best, best_gap = c, gap
    return best


@dataclass(frozen=True, eq=False)
class SupportResult:
    """F_RS^1 per robot, the virtual support force (F_RS^1 - F_RS) and who was within D of an obstacle."""

    force: FloatArray
    support: FloatArray
    active: BoolArray


def apply_support_force(force: FloatArray, position: FloatArray, obstacles: Obstacles,
                        detection_range_m: float) -> SupportResult:
    """Algorithm 4.2's F_RS^1 for every robot: cancel the push into every obstacle within D."""
    f = np.asarray(force, dtype=float)
    n_robots = f.shape[0]
    if len(obstacles) == 0:
        return SupportResult(f.copy(), np.zeros_like(f), np.zeros(n_robots, dtype=bool))
    dist, normal = obstacles.query_all(position)
    near = dist <= detection_range_m
    count = near.sum(axis=1)
    nearest = np.argmin(np.where(near, dist, np.inf), axis=1)
    rows = np.arange(n_robots)
    # The common case — at most one obstacle in range — is one vectorised projection.
    out = cancel_inward(f, normal[rows, nearest], count == 1)
    for i in np.flatnonzero(count > 1):
        out[i] = project_to_free_cone(f[i], normal[i, near[i]])
    return SupportResult(out, out - f, count > 0)


# --------------------------------------------------------------------------------------------- leader
class FollowMode(StrEnum):
    FREE = "free"
    FOLLOWING = "following"


class BoundaryEvent(StrEnum):
    """What a round of :func:`boundary_step` did: started at U, resumed at V, skipped P_{i+1}, came
    back to U with no waypoint left to skip (the destination lies inside the obstacle), or — in 3-D —
    came back to U although P_{i+1} is reachable (V was missed; the walk goes round again and P_{i+1}
    is kept)."""

    HIT = "hit"
    RESUME = "resume"
    SKIP = "skip"
    UNREACHABLE = "unreachable"
    LOOP = "loop"


@dataclass(frozen=True)
class BoundaryParams:
    """The walk's settings (fields as in :class:`ObstaclesConfig`, whose defaults are the only ones: build
    it with :meth:`from_config`); ``horizontal`` forces the following plane to be horizontal (a 2-D swarm,
    or ``follow_plane = "horizontal"``); ``planar``: the swarm is 2-D (the walk cannot leave its plane, so
    the 3-D rules below — the crossing test for V, the reachable-waypoint check at U — are not needed)."""

    detection_range_m: float
    standoff_m: float | None
    hand_rule: HandRule
    rejoin: RejoinRule
    rejoin_tolerance_m: float
    loop_radius_m: float | None
    horizontal: bool
    planar: bool = False
    # obstacles.sensing = "local": the walker's tests see the obstacle only within this range of the
    # robot (a range sensor's reach, D); None: its whole shape (the standing assumption).
    sensing_range_m: float | None = None

    @classmethod
    def from_config(cls, cfg: ObstaclesConfig, dimensions: int = 3) -> BoundaryParams:
        return cls(cfg.detection_range_m, cfg.standoff_m, cfg.hand_rule, cfg.rejoin,
                   cfg.rejoin_tolerance_m, cfg.loop_radius_m,
                   horizontal=dimensions == 2 or cfg.follow_plane is FollowPlane.HORIZONTAL,
                   planar=dimensions == 2,
                   sensing_range_m=cfg.detection_range_m if cfg.sensing is Sensing.LOCAL else None)

    @property
    def standoff(self) -> float:
        return self.detection_range_m if self.standoff_m is None else self.standoff_m

    @property
    def loop_radius(self) -> float:
        return LOOP_FRACTION * self.standoff if self.loop_radius_m is None else self.loop_radius_m


@dataclass(frozen=True)
class Free:
    """Not following: the robot runs its ordinary controller."""

    mode: ClassVar[FollowMode] = FollowMode.FREE


@dataclass(frozen=True, eq=False)
class Following:
    """Walking the boundary of obstacle ``obstacle`` since the hit point U (arrays are never mutated).

    ``hand`` is +1 for the left-hand rule, -1 for the right; ``plane_normal`` is the following plane's
    "up" and ``plane_origin`` a point of it (P_i, so that the plane contains the segment; U for a
    horizontal walk in 3-D, which keeps U's altitude); the line to rejoin runs from ``anchor`` (P_i at
    the hit) to waypoint ``target``; ``hit_progress_m`` is U's position along it. ``loop_point`` is U
    moved along the normal onto the offset surface the walk keeps to — the point a full loop passes
    again even when U was detected closer than the standoff; ``left_hit`` is set once the robot is
    ``loop_radius`` away from it (so that coming back can be told from not having left);
    ``loop_tangent`` is the walk's direction there (in 3-D, coming back is crossing the plane through
    ``loop_point`` across it). ``first_target`` and ``first_progress_m`` are ``target`` and
    ``hit_progress_m`` at the hit (in 3-D the path rule keeps looking for V on the legs from there).
    """

    obstacle: int
    hand: int
    hit_point: FloatArray
    loop_point: FloatArray
    anchor: FloatArray
    plane_normal: FloatArray
    target: int
    hit_progress_m: float
    left_hit: bool
    previous: FloatArray
    heading: FloatArray
    plane_origin: FloatArray
    loop_tangent: FloatArray
    first_target: int
    first_progress_m: float
    # Local sensing, 3-D: how often the walk has come back to U with ``target`` out of the sensor's reach.
    unseen_loops: int = 0
    mode: ClassVar[FollowMode] = FollowMode.FOLLOWING


BoundaryState = Free | Following
FREE = Free()


@dataclass(frozen=True, eq=False)
class BoundaryStep:
    """The new state; the direction to move in (unit; ``None``: use the ordinary controller); the next
    waypoint index to use; the event, with its point (U on HIT, V on RESUME, the position otherwise)."""

    state: BoundaryState
    direction: FloatArray | None
    next_index: int
    event: BoundaryEvent | None = None
    point: FloatArray | None = None


def _unit(v: FloatArray) -> FloatArray:
    length = float(np.sqrt(v @ v))
    return v / length if length > 0.0 else np.zeros(3)


def _plane_normal(s: FloatArray, n: FloatArray) -> FloatArray:
    """"Up" of the plane spanned by travel direction ``s`` and surface normal ``n``.

    Head-on (s parallel to n) any plane containing s would do; the horizontal one is taken, so a swarm
    goes round rather than over. Oriented upwards, so "left" means what it does on a map; for a vertical
    plane "up" is the horizontal left of travel (the left-hand rule then goes over the top).
    """
    m = np.cross(s, n)
    if float(m @ m) < 1e-12:
        m = _Z - (_Z @ s) * s
        if float(m @ m) < 1e-12:
            m = _X - (_X @ s) * s
    m = _unit(m)
    if abs(m[2]) > 1e-9:
        return m if m[2] > 0.0 else -m
    return m if float(m @ np.cross(_Z, s)) >= 0.0 else -m


def _round_only(shape: Shape) -> bool:
    """A cylinder unbounded both ways: nothing goes over or under it, so a walk goes round it as a
    horizontal walk does (``follow_plane = "horizontal"``: at U's altitude, meeting the line to rejoin at
    any altitude above or below). Any tilted plane cuts such a pillar in an ellipse that grows without
    bound as the plane steepens; a steep one sent a 3-D walk 24 km down the axis (campaign layout 143)."""
    return isinstance(shape, Cylinder) and bool(np.isinf(shape.z_min_m) and np.isinf(shape.z_max_m))


def _level(shape: Shape, params: BoundaryParams) -> bool:
    """A horizontal walk: a 2-D swarm, ``follow_plane = "horizontal"``, or round an unbounded cylinder."""
    return params.horizontal or _round_only(shape)


def _follow_direction(st: Following, pos: FloatArray, dist_m: float, normal: FloatArray,
                      standoff_m: float) -> FloatArray:
    """Tangent of the offset surface in the following plane, turned by the hand rule, with corrections
    toward the standoff distance and back into the plane."""
    m = st.plane_normal
    n_p = normal - (normal @ m) * m
    if float(n_p @ n_p) < 1e-18:  # the surface faces along "up": keep going as before
        return st.heading
    n_p = _unit(n_p)
    tangent = st.hand * np.cross(m, n_p)
    e_r = float(np.clip((dist_m - standoff_m) / standoff_m, -1.0, 1.0))
    e_p = float(np.clip(m @ (pos - st.plane_origin) / standoff_m, -1.0, 1.0))
    return _unit(tangent - _K_RADIAL * e_r * n_p - _K_PLANE * e_p * m)


def _progress_on(anchor: FloatArray, end: FloatArray, point: FloatArray) -> float:
    seg = end - anchor
    length = float(np.sqrt(seg @ seg))
    if length == 0.0:
        return 0.0
    return float(np.clip((point - anchor) @ seg / length, 0.0, length))


def _segments_closest(p0: FloatArray, p1: FloatArray, q0: FloatArray,
                      q1: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Distance between segment p0-p1 (3,) and each segment q0-q1 (M, 3), and the parameter on each q."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a = float(d1 @ d1)
    e = np.maximum(np.einsum("ij,ij->i", d2, d2), 1e-18)
    f = np.einsum("ij,ij->i", d2, r)
    if a <= 1e-18:
        s = np.zeros_like(f)
        t = np.clip(f / e, 0.0, 1.0)
    else:
        c, b = r @ d1, d2 @ d1
        denom = a * e - b * b
        free_s = np.clip((b * f - c * e) / np.maximum(denom, 1e-300), 0.0, 1.0)
        s = np.where(denom > 1e-12 * a * e, free_s, 0.0)  # parallel segments: any s, take 0
        t = (b * s + f) / e
        s = np.where(t < 0.0, np.clip(-c / a, 0.0, 1.0), np.where(t > 1.0, np.clip((b - c) / a, 0.0, 1.0), s))
        t = np.clip(t, 0.0, 1.0)
    gap = (p0 + s[:, None] * d1) - (q0 + t[:, None] * d2)
    return np.sqrt(np.einsum("ij,ij->i", gap, gap)), t


def way_blocked(shape: Shape, start: FloatArray, goal: FloatArray, standoff_m: float, final: bool,
                sensing_range_m: float | None = None) -> bool:
    """The way from ``start`` to waypoint ``goal`` runs into the obstacle, or ends closer to it than the
    walk's standoff — a waypoint the leader cannot reach while keeping its hand on the wall. The
    destination (``final``) only counts when the way runs into the obstacle itself.

    With ``sensing_range_m`` (local sensing; ``start`` is where the robot is, or a point it is passing)
    only what lies within that range is seen: the way up to it, and the waypoint only if it is that
    near; an obstacle beyond is not known to be there."""
    end = goal
    if sensing_range_m is not None:
        span = float(np.linalg.norm(goal - start))
        if span > sensing_range_m:
            end = start + (goal - start) * (sensing_range_m / span)
    if not np.isnan(segment_entry(shape, start, end)[0]):
        return True
    if final or end is not goal:
        return False
    return float(shape.query(goal)[0][0]) < standoff_m


def _clearance(shape: Shape, points: FloatArray, origin: FloatArray, params: BoundaryParams) -> FloatArray:
    """Each point's distance to the obstacle as the robot at ``origin`` can know it: the true distance,
    or — under local sensing — infinity for a point beyond its sensing range (nothing seen there)."""
    dist = shape.query(points)[0]
    if params.sensing_range_m is None:
        return dist
    far = np.linalg.norm(points - origin, axis=1) > params.sensing_range_m
    return np.where(far, np.inf, dist)


def _start(pos: FloatArray, waypoints: FloatArray, next_index: int, obstacles: Obstacles,
           params: BoundaryParams) -> BoundaryStep:
    """FREE: an encounter is an obstacle within D that blocks the way to P_{i+1}."""
    dist, normal = obstacles.query_all(pos)
    goal = waypoints[next_index]
    final = next_index == waypoints.shape[0] - 1
    for k in np.argsort(dist[0]):
        d_k, n_k = float(dist[0, k]), normal[0, k]
        if d_k > params.detection_range_m:
            break
        if not way_blocked(obstacles.shapes[k], pos, goal, params.standoff, final, params.sensing_range_m):
            continue
        anchor = waypoints[next_index - 1]
        s = _unit(goal - anchor)
        if not s.any():
            s = _unit(goal - pos)
        level = _level(obstacles.shapes[k], params)
        m = _Z.copy() if level else _plane_normal(s, n_k)
        if params.hand_rule is HandRule.SHORTER:
            # The side whose tangent turns less from the travel direction; left on a tie.
            hand = 1 if float(np.cross(m, n_k) @ s) >= 0.0 else -1
        else:
            hand = 1 if params.hand_rule is HandRule.LEFT else -1
        loop_point = pos + (params.standoff - d_k) * n_k
        # A horizontal walk in 3-D keeps U's altitude: the plane through P_i would pull the robot to P_i's
        # altitude, where a climbing or descending segment may never be met.
        origin = pos.copy() if level and not params.planar else anchor.copy()
        st = Following(int(k), hand, pos.copy(), loop_point, anchor.copy(), m, next_index,
                       _progress_on(anchor, goal, pos), False, pos.copy(), s, origin, s, next_index,
                       _progress_on(anchor, goal, pos))
        heading = _follow_direction(st, pos, d_k, n_k, params.standoff)
        return BoundaryStep(replace(st, heading=heading, loop_tangent=heading), heading, next_index,
                            BoundaryEvent.HIT,
                            pos.copy())
    return BoundaryStep(FREE, None, next_index)


def _legs(anchor: FloatArray, waypoints: FloatArray,
          ends_idx: list[int]) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """The legs V may lie on — from ``anchor`` (P_i at the hit) through the waypoints ``ends_idx`` — as
    (starts, ends, lengths, arc length at each start)."""
    ends = waypoints[ends_idx]
    starts = np.vstack([anchor[None], waypoints[ends_idx[:-1]]])
    lengths = np.linalg.norm(ends - starts, axis=1)
    return starts, ends, lengths, np.concatenate(([0.0], np.cumsum(lengths)[:-1]))


def _rejoin_point(st: Following, pos: FloatArray, waypoints: FloatArray, obstacles: Obstacles,
                  params: BoundaryParams) -> tuple[int, FloatArray] | None:
    """(new next index, V) if this round's move reached a point V where the robot may leave."""
    shape = obstacles.shapes[st.obstacle]
    last = waypoints.shape[0] - 1
    ends_idx = [st.target]
    if params.rejoin is RejoinRule.PATH:
        # Later segments up to the first waypoint the walk can reach (the ones the skip rule would
        # reach one loop at a time), and one more: the walk, a little outside the standoff, may cross
        # the path just beyond that waypoint.
        ends_idx = _path_candidates(shape, waypoints, st.target, params, pos)
    starts, ends, lengths, cum = _legs(st.anchor, waypoints, ends_idx)
    gap, t = _segments_closest(st.previous, pos, starts, ends)
    progress = cum + t * lengths
    tol = params.rejoin_tolerance_m
    for c in np.argsort(-progress):
        if gap[c] > tol or progress[c] <= st.hit_progress_m + tol:
            continue
        v = starts[c] + t[c] * (ends[c] - starts[c])
        if not way_blocked(shape, v, ends[c], params.standoff, ends_idx[c] == last, params.sensing_range_m):
            return ends_idx[c], v
    if params.planar:
        return None
    if params.rejoin is RejoinRule.PATH and st.target != st.first_target:
        # 3-D after a skip: the legs from the hit on, not P_i P_{i+2} — a line that cuts the corner of a
        # path bending at a waypoint inside the obstacle may pass nowhere near the walk.
        ends_idx = _path_candidates(shape, waypoints, st.first_target, params, pos)
        starts, ends, lengths, cum = _legs(st.anchor, waypoints, ends_idx)
        st = replace(st, hit_progress_m=st.first_progress_m)
    return _crossing_point(st, pos, shape, starts, ends, cum, lengths, np.array(ends_idx), last, params)


def _first_reachable(shape: Shape, waypoints: FloatArray, target: int, params: BoundaryParams,
                     origin: FloatArray) -> int:
    """The first waypoint from ``target`` on at least the standoff from the obstacle (else the last), as
    the robot at ``origin`` knows it (:func:`_clearance`)."""
    last = waypoints.shape[0] - 1
    dist = _clearance(shape, waypoints[target:], origin, params)
    reachable = np.flatnonzero(dist >= params.standoff)
    return target + (int(reachable[0]) if reachable.size else last - target)


def _path_candidates(shape: Shape, waypoints: FloatArray, target: int, params: BoundaryParams,
                     origin: FloatArray) -> list[int]:
    """The path rule's ends of the legs where V may lie: up to the first reachable waypoint, and one more."""
    first = _first_reachable(shape, waypoints, target, params, origin)
    return list(range(target, min(first + 1, waypoints.shape[0] - 1) + 1))


def _crossing_point(st: Following, pos: FloatArray, shape: Shape, starts: FloatArray, ends: FloatArray,
                    cum: FloatArray, lengths: FloatArray, ends_idx: NDArray[np.int64], last: int,
                    params: BoundaryParams) -> tuple[int, FloatArray] | None:
    """3-D: V where this round's move crosses the plane through a segment spanned by it and the following
    plane's "up" (the segment's "curtain" across the walk), near enough to the segment.

    In 2-D a walk round the obstacle must cross the line; in 3-D meeting a line is a codimension-2 event,
    and the walker — held in its plane by a proportional correction against its topology force — runs
    some metres out of the plane (13 m in issue #13's sphere case), so a move never passes within
    ``rejoin_tolerance_m`` of the line and V is never found. The curtain is met by any walk that goes
    round in the plane. The crossing point may lie up to the standoff (the walk's own scale) from the
    segment — the legs after P_{i+1} (the path rule) leave the plane at an angle, and Table II steers a
    resumed robot back to the path — and the way on must be clear from it as from V. A horizontal walk
    keeps U's altitude and may meet a climbing segment any distance above or below it.
    """
    m = st.plane_normal
    move = pos - st.previous
    reach = np.inf if _level(shape, params) else params.standoff
    found: list[tuple[float, int, FloatArray]] = []
    for c in range(starts.shape[0]):
        seg = ends[c] - starts[c]
        w = np.cross(seg, m)
        w_len = float(np.sqrt(w @ w))
        if lengths[c] <= 0.0 or w_len <= 1e-9 * lengths[c]:
            continue  # the segment runs along "up": it has no curtain across the walk
        w = w / w_len
        before, after = float((st.previous - starts[c]) @ w), float((pos - starts[c]) @ w)
        if before == after or before * after > 0.0 or (before == 0.0 and after != 0.0):
            continue  # no sign change in this move (a start exactly on the curtain was counted before)
        q = st.previous + (before / (before - after)) * move
        along = float((q - starts[c]) @ seg) / (lengths[c] * lengths[c])
        if not 0.0 <= along <= 1.0:
            continue
        v = starts[c] + along * seg
        progress = float(cum[c] + along * lengths[c])
        if float(np.linalg.norm(q - v)) > reach or progress <= st.hit_progress_m + params.rejoin_tolerance_m:
            continue
        final = int(ends_idx[c]) == last
        if way_blocked(shape, v, ends[c], params.standoff, final, params.sensing_range_m) or \
                way_blocked(shape, q, ends[c], params.standoff, final, params.sensing_range_m):
            continue
        found.append((progress, int(ends_idx[c]), v))
    if not found:
        return None
    _, idx, v = max(found, key=lambda f: f[0])
    return idx, v


def _back_at_u(st: Following, pos: FloatArray, params: BoundaryParams) -> bool:
    """This round's move passed U again (pushed out to the standoff: ``loop_point``).

    Within ``loop_radius`` of it; or, in 3-D, across the plane through it perpendicular to the walk's
    direction there, forwards and within the standoff of it — passing near a point is, like meeting a
    line, a codimension-2 event in 3-D, and a walk held some metres out of its plane would go round for
    ever without either."""
    back = st.loop_point
    if float(_segments_closest(st.previous, pos, back[None], back[None])[0][0]) <= params.loop_radius:
        return True
    if params.planar:
        return False
    t0 = st.loop_tangent
    before, after = float((st.previous - back) @ t0), float((pos - back) @ t0)
    if not before < 0.0 <= after:
        return False
    q = st.previous + (before / (before - after)) * (pos - st.previous)
    return float(np.linalg.norm(q - back)) <= params.standoff


def boundary_step(state: BoundaryState, position: FloatArray, waypoints: FloatArray, next_index: int,
                  obstacles: Obstacles, params: BoundaryParams) -> BoundaryStep:
    """One control round of Algorithm 4.1 for one robot (the leader or a temporary leader).

    ``position`` is the robot's believed position (3,), ``waypoints`` the path (K, 3) and ``next_index``
    the index of P_{i+1} from the ordinary controller. While FOLLOWING the state owns the waypoint index
    (the caller must use the returned ``next_index`` and not advance it itself); in FREE the returned
    direction is ``None`` and the index comes back unchanged.
    """
    pos = np.asarray(position, dtype=float)
    wp = np.asarray(waypoints, dtype=float)
    if isinstance(state, Free):
        if len(obstacles) == 0 or not 0 < next_index < wp.shape[0]:
            return BoundaryStep(FREE, None, next_index)
        return _start(pos, wp, next_index, obstacles, params)

    rejoin = _rejoin_point(state, pos, wp, obstacles, params)
    if rejoin is not None:
        return BoundaryStep(FREE, None, rejoin[0], BoundaryEvent.RESUME, rejoin[1])

    event: BoundaryEvent | None = None
    shape = obstacles.shapes[state.obstacle]
    target, progress, left = state.target, state.hit_progress_m, state.left_hit
    u, back = state.hit_point, state.loop_point
    unseen_loops = state.unseen_loops
    if not left:
        left = float(np.linalg.norm(pos - back)) > params.loop_radius
    elif _back_at_u(state, pos, params):
        # Back at U: in 2-D the walk has gone round the whole obstacle without meeting the segment, so
        # the waypoint is inside it: take the next one, from the same P_i. In 3-D the walk covers one
        # closed curve, not the obstacle: coming back proves nothing about a waypoint at least the
        # standoff from the obstacle (issue #13: waypoints 1.8 km away were skipped). It only means V was
        # missed; walk round again.
        left = False
        # Local sensing: a waypoint beyond the sensor's reach is not known to be blocked, so the first
        # time back it counts as clear (V was missed: walk round again); the second time, the walk is
        # taken for the proof it is in 2-D (a waypoint inside a large obstacle is never in reach).
        unseen = params.sensing_range_m is not None and \
            float(np.linalg.norm(wp[target] - pos)) > params.sensing_range_m
        if not params.planar and ((unseen and unseen_loops == 0) or (not unseen and not way_blocked(
                shape, wp[target], wp[target], params.standoff, target == wp.shape[0] - 1))):
            event = BoundaryEvent.LOOP
            unseen_loops += int(unseen)
        elif target < wp.shape[0] - 1:
            target += 1
            progress = _progress_on(state.anchor, wp[target], u)
            event = BoundaryEvent.SKIP
            unseen_loops = 0
        else:
            event = BoundaryEvent.UNREACHABLE
    dist, normal = shape.query(pos)
    plane, origin = state.plane_normal, state.plane_origin
    if event in (BoundaryEvent.SKIP, BoundaryEvent.LOOP) and not _level(shape, params):
        # 3-D: the walk went round its plane without meeting V. Turn the plane to contain the line to
        # rejoin, as at a hit: P_i P_{i+2} under the segment rule; under the path rule the leg that
        # leaves the obstacle (into the first reachable waypoint) — the plane of the leg into P_{i+1}
        # may pass hundreds of metres from the next leg where the path bends inside the obstacle.
        if params.rejoin is RejoinRule.SEGMENT:
            start, end = state.anchor, wp[target]
        else:
            f = _first_reachable(shape, wp, target, params, pos)
            start, end = (state.anchor if f == state.first_target else wp[f - 1]), wp[f]
        plane, origin = _plane_normal(_unit(end - start), normal[0]), start.copy()
    state = replace(state, plane_normal=plane, plane_origin=origin)
    heading = _follow_direction(state, pos, float(dist[0]), normal[0], params.standoff)
    st = replace(state, target=target, hit_progress_m=progress, left_hit=left, previous=pos.copy(),
                 heading=heading, unseen_loops=unseen_loops)
    return BoundaryStep(st, heading, target, event, None if event is None else pos.copy())
