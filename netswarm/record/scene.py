"""The Foxglove 3-D scene of a run: ``foxglove.SceneUpdate`` messages on the ``world`` frame.

Topics (each its own toggle in Foxglove's 3-D panel):

* ``/scene/robots`` — one entity per robot (``robot/0017``): a sphere coloured by role (leaderless,
  leader, follower, failed), ``ROBOT_DIAMETER_RD`` x Rd across, so the swarm reads at the whole-swarm
  zoom while neighbours at Rd stay well apart;
* ``/scene/labels`` — one entity per robot (``label/0017``): its id, and its hop index when it has one
  (``17 h3``), as text sized in metres (``LABEL_HEIGHT_RD`` x Rd) just beyond the robot along +x
  (above it in the layout's top-down view, where +x points up), so a label never covers a robot at
  any zoom and can be hidden on its own;
* ``/scene/forces`` — one entity per robot (``force/0017``): arrows for F_G, F_T and F_RS;
* ``/scene/links/believed`` — the links each robot believes in: a line from the robot to every robot in
  its neighbour table (an entry kept for a robot that has left shows as a link longer than Rc);
* ``/scene/links/true`` — the true Rc-graph at the same instant;
* ``/scene/static`` — the preplanned path (line strip), source and destination markers, and the
  obstacles (spheres, cylinders — an unbounded one drawn 200 m tall — and boxes, ``obstacle/K``).

Every update is a full resend of its topic's entities under stable ids; the first message of each
topic deletes whatever a viewer still shows from an earlier run, failed robots' force arrows are
deleted explicitly, and the end of the run deletes all force arrows (nothing pushes a stopped swarm).

The robots' entities have a fixed layout (zero-padded ids), so a whole update is one numpy structured
array (:mod:`netswarm.record.pbwire`) instead of thousands of Python objects. Labels are as long as
their text (a viewer draws a label's background as wide as its string, padding included): they are
grouped by length, one fixed-layout array per length.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from netswarm.geometry.obstacles import Cylinder, Obstacles, Shape, Sphere
from netswarm.radio.packets import Role
from netswarm.record.pbwire import (
    RepeatedRows,
    Row,
    RowField,
    enc_bool,
    enc_bytes,
    enc_double,
    enc_packed,
    enc_string,
    enc_varint_field,
)

__all__ = ["SceneEncoder", "obstacle_entity"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

FRAME = "world"

_VEC3 = Row((RowField("x", 1, "double"), RowField("y", 2, "double"), RowField("z", 3, "double")))
_QUAT = Row((RowField("x", 1, "double"), RowField("y", 2, "double"), RowField("z", 3, "double"),
             RowField("w", 4, "double")))
_COLOR = Row((RowField("r", 1, "double"), RowField("g", 2, "double"), RowField("b", 3, "double"),
              RowField("a", 4, "double")))
_POSE = Row((RowField("position", 1, _VEC3), RowField("orientation", 2, _QUAT)))
_SPHERE = Row((RowField("pose", 1, _POSE), RowField("size", 2, _VEC3), RowField("color", 3, _COLOR)))
_ARROW = Row((RowField("pose", 1, _POSE), RowField("shaft_length", 2, "double"),
              RowField("shaft_diameter", 3, "double"), RowField("head_length", 4, "double"),
              RowField("head_diameter", 5, "double"), RowField("color", 6, _COLOR)))
_POINT = Row((RowField("x", 1, "double"), RowField("y", 2, "double"), RowField("z", 3, "double")))
_POINTS = _POINT.repeated(5)  # LinePrimitive.points

# RGBA per Role value; a robot that is not alive is drawn as FAILED whatever its last role.
ROLE_COLOURS: dict[int, tuple[float, float, float, float]] = {
    int(Role.LEADERLESS): (0.30, 0.60, 1.00, 1.0),
    int(Role.LEADER): (1.00, 0.35, 0.20, 1.0),
    int(Role.FOLLOWER): (0.30, 0.85, 0.40, 1.0),
    int(Role.FAILED): (0.35, 0.35, 0.35, 0.6),
}
FORCE_COLOURS = {"g": (0.2, 0.4, 1.0, 1.0), "t": (1.0, 0.6, 0.1, 1.0), "rs": (0.1, 0.9, 0.3, 1.0)}
ROBOT_DIAMETER_RD = 0.35  # robot sphere, in units of Rd: ~91 m at the paper's Rd = 260 m
LABEL_HEIGHT_RD = 0.3  # label line height (metres, scaled with the view), in units of Rd: ~78 m
LABEL_COLOUR = (0.92, 0.92, 0.92, 1.0)
_FORCE_UNIT_RD = 0.15  # arrow thickness and length cap, in units of Rd (independent of the sphere)

# SceneUpdate fields and SceneEntity fields (foxglove/SceneUpdate.proto, foxglove/SceneEntity.proto).
_SU_DELETIONS, _SU_ENTITIES = 1, 2
_SE_FRAME, _SE_ID, _SE_ARROWS, _SE_CUBES, _SE_SPHERES, _SE_CYLINDERS, _SE_LINES, _SE_TEXTS = (
    2, 3, 7, 8, 9, 10, 11, 13)
OBSTACLE_COLOUR = (0.85, 0.25, 0.25, 0.45)
_UNBOUNDED_CYLINDER_HEIGHT_M = 200.0
_LINE_STRIP, _LINE_LIST = 0, 2
_DELETE_MATCHING_ID, _DELETE_ALL = 0, 1


def _pose_bytes(x: float = 0.0, y: float = 0.0, z: float = 0.0, yaw_rad: float = 0.0) -> bytes:
    pos = enc_double(1, x) + enc_double(2, y) + enc_double(3, z)
    if yaw_rad == 0.0:
        return enc_bytes(1, pos) + enc_bytes(2, enc_double(4, 1.0))
    quat = enc_double(3, float(np.sin(yaw_rad / 2.0))) + enc_double(4, float(np.cos(yaw_rad / 2.0)))
    return enc_bytes(1, pos) + enc_bytes(2, quat)


def obstacle_entity(k: int, shape: Shape) -> bytes:
    """One obstacle as a ``SceneEntity`` (sphere, cylinder or box primitive) with id ``obstacle/K``."""
    c = [float(v) for v in shape.centre]
    colour = enc_bytes(_color_field(shape), _color_bytes(OBSTACLE_COLOUR))
    if isinstance(shape, Sphere):
        d = 2.0 * shape.radius_m
        field, body = _SE_SPHERES, (enc_bytes(1, _pose_bytes(*c)) + enc_bytes(2, _size_bytes(d, d, d))
                                    + colour)
    elif isinstance(shape, Cylinder):
        lo, hi = shape.z_min_m, shape.z_max_m
        if not (np.isfinite(lo) and np.isfinite(hi)):
            lo, hi = c[2] - _UNBOUNDED_CYLINDER_HEIGHT_M / 2, c[2] + _UNBOUNDED_CYLINDER_HEIGHT_M / 2
        d = 2.0 * shape.radius_m
        field = _SE_CYLINDERS
        body = (enc_bytes(1, _pose_bytes(c[0], c[1], (lo + hi) / 2.0))
                + enc_bytes(2, _size_bytes(d, d, hi - lo)) + enc_double(3, 1.0) + enc_double(4, 1.0)
                + colour)
    else:
        size = [2.0 * float(v) for v in shape.half_m]
        field = _SE_CUBES
        body = (enc_bytes(1, _pose_bytes(c[0], c[1], c[2], yaw_rad=shape.yaw_rad))
                + enc_bytes(2, _size_bytes(size[0], size[1], size[2])) + colour)
    entity = enc_string(_SE_FRAME, FRAME) + enc_string(_SE_ID, f"obstacle/{k}") + enc_bytes(field, body)
    return enc_bytes(_SU_ENTITIES, entity)


def _size_bytes(x: float, y: float, z: float) -> bytes:
    return enc_double(1, x) + enc_double(2, y) + enc_double(3, z)


def _color_field(shape: Shape) -> int:
    # CylinderPrimitive has bottom_scale and top_scale before its colour; the others go pose, size, colour.
    return 5 if isinstance(shape, Cylinder) else 3


def _color_bytes(rgba: tuple[float, float, float, float]) -> bytes:
    return b"".join(enc_double(i + 1, v) for i, v in enumerate(rgba))


def _timestamp(t_ns: int) -> bytes:
    sec, nsec = divmod(t_ns, 1_000_000_000)
    return enc_varint_field(1, sec) + enc_varint_field(2, nsec)


def deletion(t_ns: int, entity_id: str | None) -> bytes:
    """One ``SceneEntityDeletion``: of ``entity_id``, or of every entity when it is None."""
    body = enc_bytes(1, _timestamp(t_ns))
    if entity_id is None:
        body += enc_varint_field(2, _DELETE_ALL)
    else:
        body += enc_varint_field(2, _DELETE_MATCHING_ID) + enc_string(3, entity_id)
    return enc_bytes(_SU_DELETIONS, body)


def _line_entity(entity_id: str, kind: int, points: FloatArray, thickness_px: float,
                 rgba: tuple[float, float, float, float], indices: IntArray | None = None) -> bytes:
    """A ``SceneEntity`` holding one LinePrimitive (thickness in screen pixels).

    With ``indices`` the lines join ``points[indices]``: a link list then stores every robot's position
    once and 4 bytes per endpoint, instead of a 29-byte point per endpoint.
    """
    rows = _POINTS.empty(points.shape[0])
    rows["x"], rows["y"], rows["z"] = points[:, 0], points[:, 1], points[:, 2]
    line = (enc_varint_field(1, kind) + enc_bytes(2, _pose_bytes()) + enc_double(3, thickness_px)
            + enc_bool(4, True) + rows.tobytes() + enc_bytes(6, _color_bytes(rgba)))
    if indices is not None:
        if indices.shape[0] == 0:
            # An empty index list would mean "use every point in order": draw nothing instead.
            line = (enc_varint_field(1, kind) + enc_bytes(2, _pose_bytes()) + enc_double(3, thickness_px)
                    + enc_bool(4, True) + enc_bytes(6, _color_bytes(rgba)))
        else:
            line += enc_packed(8, indices.astype("<u4"))
    entity = enc_string(_SE_FRAME, FRAME) + enc_string(_SE_ID, entity_id) + enc_bytes(_SE_LINES, line)
    return enc_bytes(_SU_ENTITIES, entity)


def _sphere_entity(entity_id: str, at: FloatArray, diameter_m: float,
                   rgba: tuple[float, float, float, float], label: str, label_height_m: float) -> bytes:
    """A sphere with a label sized in metres just beyond it along +x (clear of it at every zoom)."""
    size = enc_double(1, diameter_m) + enc_double(2, diameter_m) + enc_double(3, diameter_m)
    sphere = (enc_bytes(1, _pose_bytes(*at.tolist())) + enc_bytes(2, size)
              + enc_bytes(3, _color_bytes(rgba)))
    above = 0.5 * diameter_m + 0.6 * label_height_m
    text = (enc_bytes(1, _pose_bytes(at[0] + above, at[1], at[2])) + enc_bool(2, True)
            + enc_double(3, label_height_m) + enc_bool(4, False) + enc_bytes(5, _color_bytes(LABEL_COLOUR))
            + enc_string(6, label))
    entity = (enc_string(_SE_FRAME, FRAME) + enc_string(_SE_ID, entity_id)
              + enc_bytes(_SE_SPHERES, sphere) + enc_bytes(_SE_TEXTS, text))
    return enc_bytes(_SU_ENTITIES, entity)


def arrow_orientation(direction: FloatArray) -> FloatArray:
    """Quaternions (x, y, z, w) turning the +x axis onto each row of ``direction`` (zero rows: identity)."""
    norm = np.linalg.norm(direction, axis=1)
    safe = np.where(norm > 0.0, norm, 1.0)
    d = direction / safe[:, None]
    # Half-way quaternion between +x and d: w = 1 + d.x, xyz = (+x) x d = (0, -d.z, d.y).
    q = np.stack((np.zeros_like(d[:, 0]), -d[:, 2], d[:, 1], 1.0 + d[:, 0]), axis=1)
    opposite = q[:, 3] < 1e-9
    q[opposite] = (0.0, 0.0, 1.0, 0.0)  # pointing along -x: half a turn about z
    q[norm == 0.0] = (0.0, 0.0, 0.0, 1.0)
    return q / np.linalg.norm(q, axis=1)[:, None]


class SceneEncoder:
    """Builds the scene topics' SceneUpdate bytes for one run (N robots, one path)."""

    def __init__(self, n_robots: int, waypoints: FloatArray, desired_m: float,
                 obstacles: Obstacles | None = None) -> None:
        self.n = n_robots
        self.obstacles = obstacles if obstacles is not None else Obstacles()
        digits = len(str(max(0, n_robots - 1)))
        self.diameter_m = ROBOT_DIAMETER_RD * desired_m
        self.unit_m = _FORCE_UNIT_RD * desired_m
        self.label_height_m = LABEL_HEIGHT_RD * desired_m
        # Label centre beyond the robot's along +x, screen-up in the layout's top-down view
        # (analysis/foxglove_layout.json, thetaOffset 90): clear of the sphere by a tenth of a line.
        self.label_offset_m = 0.5 * self.diameter_m + 0.6 * self.label_height_m
        ids = [f"{i:0{digits}d}" for i in range(n_robots)]
        robot = Row((RowField("frame_id", _SE_FRAME, f"string:{len(FRAME)}"),
                     RowField("id", _SE_ID, f"string:{6 + digits}"),
                     RowField("sphere", _SE_SPHERES, _SPHERE)))
        force = Row((RowField("frame_id", _SE_FRAME, f"string:{len(FRAME)}"),
                     RowField("id", _SE_ID, f"string:{6 + digits}"),
                     RowField("g", _SE_ARROWS, _ARROW), RowField("t", _SE_ARROWS, _ARROW),
                     RowField("rs", _SE_ARROWS, _ARROW)))
        self._robots = robot.repeated(_SU_ENTITIES)
        self._forces = force.repeated(_SU_ENTITIES)
        self._robot_rows = self._robots.empty(n_robots)
        r = self._robot_rows
        r["frame_id"] = FRAME.encode()
        r["id"] = np.array([f"robot/{s}".encode() for s in ids])
        r["sphere.pose.orientation.w"] = 1.0
        for c in ("x", "y", "z"):
            r[f"sphere.size.{c}"] = self.diameter_m
        self._label_ids = np.array([f"label/{s}".encode() for s in ids])
        self._id_text = [str(i) for i in range(n_robots)]
        self._label_layouts: dict[int, RepeatedRows] = {}
        self._label_hop: IntArray | None = None
        self._label_groups: list[tuple[IntArray, NDArray[np.void]]] = []
        self._force_rows = self._forces.empty(n_robots)
        f = self._force_rows
        f["frame_id"] = FRAME.encode()
        self.force_ids = [f"force/{s}" for s in ids]
        f["id"] = np.array([s.encode() for s in self.force_ids])
        for arrow, rgba in FORCE_COLOURS.items():
            for c, v in zip(("r", "g", "b", "a"), rgba, strict=True):
                f[f"{arrow}.color.{c}"] = v
            f[f"{arrow}.shaft_diameter"] = 0.1 * self.unit_m
            f[f"{arrow}.head_diameter"] = 0.25 * self.unit_m
        self._palette = np.zeros((max(ROLE_COLOURS) + 1, 4))
        for role, rgba in ROLE_COLOURS.items():
            self._palette[role] = rgba
        self.waypoints = np.asarray(waypoints, dtype=float)
        self._first = {"robots": True, "labels": True, "forces": True, "believed": True, "true": True,
                       "static": True}
        self._was_alive = np.ones(n_robots, dtype=bool)
        self._static: bytes | None = None

    def _prefix(self, topic: str, t_ns: int) -> bytes:
        if self._first[topic]:
            self._first[topic] = False
            return deletion(t_ns, None)
        return b""

    def robots(self, t_ns: int, pos: FloatArray, role: IntArray, alive: BoolArray) -> bytes:
        r = self._robot_rows
        r["sphere.pose.position.x"] = pos[:, 0]
        r["sphere.pose.position.y"] = pos[:, 1]
        r["sphere.pose.position.z"] = pos[:, 2]
        shown = np.where(alive, np.clip(role, 0, self._palette.shape[0] - 1), int(Role.FAILED))
        rgba = self._palette[shown]
        for k, c in enumerate(("r", "g", "b", "a")):
            r[f"sphere.color.{c}"] = rgba[:, k]
        return self._prefix("robots", t_ns) + r.tobytes()

    def _label_layout(self, width: int) -> RepeatedRows:
        layout = self._label_layouts.get(width)
        if layout is None:
            text = Row((RowField("pose", 1, _POSE), RowField("billboard", 2, "bool"),
                        RowField("font_size", 3, "double"), RowField("scale_invariant", 4, "bool"),
                        RowField("color", 5, _COLOR), RowField("text", 6, f"string:{width}")))
            entity = Row((RowField("frame_id", _SE_FRAME, f"string:{len(FRAME)}"),
                          RowField("id", _SE_ID, f"string:{len(self._label_ids[0])}"),
                          RowField("text", _SE_TEXTS, text)))
            layout = self._label_layouts[width] = entity.repeated(_SU_ENTITIES)
        return layout

    def labels(self, t_ns: int, pos: FloatArray, hop: IntArray) -> bytes:
        """Each robot's id (and hop index, if it has one) just beyond it along +x, as long as its text."""
        if self._label_hop is None or not np.array_equal(hop, self._label_hop):
            self._label_groups = self._label_rows(hop)
            self._label_hop = hop.copy()
        out = [self._prefix("labels", t_ns)]
        for idx, rows in self._label_groups:
            rows["text.pose.position.x"] = pos[idx, 0] + self.label_offset_m
            rows["text.pose.position.y"] = pos[idx, 1]
            rows["text.pose.position.z"] = pos[idx, 2]
            out.append(rows.tobytes())
        return b"".join(out)

    def _label_rows(self, hop: IntArray) -> list[tuple[IntArray, NDArray[np.void]]]:
        """The label rows for these hop indices, one fixed-layout array per text length.

        The texts change only when a hop index does (never without a leader), so the rows are built
        then and only their positions are filled per update.
        """
        texts = [f"{i} h{h}" if h >= 0 else i for i, h in zip(self._id_text, hop.tolist(), strict=True)]
        encoded = np.array([t.encode() for t in texts])
        widths = np.char.str_len(encoded)
        groups: list[tuple[IntArray, NDArray[np.void]]] = []
        for width in np.unique(widths).tolist():
            idx = np.flatnonzero(widths == width)
            rows = self._label_layout(width).empty(idx.shape[0])
            rows["frame_id"] = FRAME.encode()
            rows["id"] = self._label_ids[idx]
            rows["text.pose.orientation.w"] = 1.0
            rows["text.billboard"] = 1
            rows["text.font_size"] = self.label_height_m
            rows["text.scale_invariant"] = 0  # sized in metres: scales with the view, as the spheres do
            for c, v in zip(("r", "g", "b", "a"), LABEL_COLOUR, strict=True):
                rows[f"text.color.{c}"] = v
            rows["text.text"] = encoded[idx]
            groups.append((idx, rows))
        return groups

    def forces(self, t_ns: int, pos: FloatArray, f_g: FloatArray, f_t: FloatArray, f_rs: FloatArray,
               alive: BoolArray) -> bytes:
        f = self._force_rows
        out = self._prefix("forces", t_ns)
        newly_failed = np.flatnonzero(self._was_alive & ~alive)
        self._was_alive = alive.copy()
        for i in newly_failed.tolist():
            out += deletion(t_ns, self.force_ids[i])
        n = self.n
        # One orientation call for all three arrows: at small N numpy's per-call cost dominates.
        q_all = arrow_orientation(np.concatenate((f_g, f_t, f_rs)))
        for k_arrow, (arrow, vec) in enumerate((("g", f_g), ("t", f_t), ("rs", f_rs))):
            length = np.sqrt(np.einsum("ij,ij->i", vec, vec))
            q = q_all[k_arrow * n:(k_arrow + 1) * n]
            f[f"{arrow}.pose.position.x"] = pos[:, 0]
            f[f"{arrow}.pose.position.y"] = pos[:, 1]
            f[f"{arrow}.pose.position.z"] = pos[:, 2]
            for k, c in enumerate(("x", "y", "z", "w")):
                f[f"{arrow}.pose.orientation.{c}"] = q[:, k]
            # Forces are in metres (eqs. 1-5); drawn 1:1, capped so one outlier cannot hide the swarm.
            shown = np.minimum(length, 20.0 * self.unit_m)
            f[f"{arrow}.shaft_length"] = 0.8 * shown
            f[f"{arrow}.head_length"] = 0.2 * shown
        alive_rows = f[alive] if not alive.all() else f
        return out + alive_rows.tobytes()

    def forces_deleted(self, t_ns: int) -> bytes:
        """Explicit deletion of every force arrow (the run has ended)."""
        return b"".join(deletion(t_ns, i) for i in self.force_ids)

    def believed_links(self, t_ns: int, pos: FloatArray, owner: IntArray, neighbour: IntArray) -> bytes:
        """Every table entry as a line from its owner to that neighbour (one segment per direction).

        An entry for a robot that has moved out of range shows as a believed link longer than Rc.
        """
        idx = np.empty(2 * owner.shape[0], dtype=np.int64)
        idx[0::2], idx[1::2] = owner, neighbour
        return self._prefix("believed", t_ns) + _line_entity("links/believed", _LINE_LIST, pos, 1.5,
                                                             (1.0, 1.0, 0.3, 0.7), idx)

    def true_links(self, t_ns: int, pos: FloatArray, src: IntArray, dst: IntArray) -> bytes:
        """The true Rc-graph, one segment per undirected pair."""
        und = src < dst
        idx = np.empty(2 * int(und.sum()), dtype=np.int64)
        idx[0::2], idx[1::2] = src[und], dst[und]
        return self._prefix("true", t_ns) + _line_entity("links/true", _LINE_LIST, pos, 1.0,
                                                         (0.8, 0.8, 0.8, 0.5), idx)

    def static(self, t_ns: int) -> bytes:
        """Path, source and destination: never change, so encoded once and resent as they are."""
        if self._static is None:
            wp = self.waypoints
            d, h = 3 * self.unit_m, self.label_height_m
            self._static = (_line_entity("path", _LINE_STRIP, wp, 2.0, (1.0, 1.0, 1.0, 0.8))
                            + _sphere_entity("source", wp[0], d, (0.2, 1.0, 0.2, 0.5), "S", h)
                            + _sphere_entity("destination", wp[-1], d, (1.0, 0.2, 0.2, 0.5), "T", h)
                            + b"".join(obstacle_entity(k, sh) for k, sh in enumerate(self.obstacles.shapes)))
        return self._prefix("static", t_ns) + self._static
