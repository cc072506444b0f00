"""The hand-encoded protobuf: scene updates and robot rows decode with the real schemas to what was meant."""

from __future__ import annotations

from typing import Any

import foxglove
import numpy as np
import pytest
from foxglove.channels import SceneUpdateChannel
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

from netswarm.radio.packets import Role
from netswarm.record.scene import (
    LABEL_HEIGHT_RD,
    ROBOT_DIAMETER_RD,
    ROLE_COLOURS,
    SceneEncoder,
    arrow_orientation,
)
from netswarm.record.schemas import ROBOT_FIELDS, ROBOT_ROWS, SCHEMA_DATA


def _message_class(schema_data: bytes, name: str) -> Any:
    pool = descriptor_pool.DescriptorPool()
    for f in descriptor_pb2.FileDescriptorSet.FromString(schema_data).file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(name))


def _scene_update() -> Any:
    schema = SceneUpdateChannel("/s", context=foxglove.Context()).schema()
    assert schema is not None and schema.name == "foxglove.SceneUpdate"
    return _message_class(schema.data, "foxglove.SceneUpdate")


def test_robot_entities_have_stable_ids_positions_and_role_colours() -> None:
    su = _scene_update()
    enc = SceneEncoder(12, np.array([[0.0, 0, 0], [500, 0, 0]]), 260.0)
    pos = np.arange(36, dtype=float).reshape(12, 3)
    role = np.full(12, int(Role.FOLLOWER))
    role[4] = int(Role.LEADER)
    alive = np.ones(12, dtype=bool)
    alive[7] = False
    first = su.FromString(enc.robots(5, pos, role, alive))
    assert len(first.deletions) == 1 and first.deletions[0].type == 1  # ALL: clears an earlier run
    second = su.FromString(enc.robots(6, pos, role, alive))
    assert len(second.deletions) == 0
    assert [e.id for e in second.entities] == [f"robot/{i:02d}" for i in range(12)]
    e = second.entities[4]
    assert e.frame_id == "world"
    assert len(e.texts) == 0  # labels are their own topic, so they can be hidden
    p = e.spheres[0].pose.position
    assert (p.x, p.y, p.z) == (12.0, 13.0, 14.0)
    assert e.spheres[0].size.x == pytest.approx(ROBOT_DIAMETER_RD * 260.0)
    c = e.spheres[0].color
    assert (c.r, c.g, c.b, c.a) == ROLE_COLOURS[int(Role.LEADER)]
    f = second.entities[7].spheres[0].color
    assert (f.r, f.g, f.b, f.a) == ROLE_COLOURS[int(Role.FAILED)]


def test_labels_are_as_long_as_their_text_and_sit_clear_of_their_robot() -> None:
    su = _scene_update()
    enc = SceneEncoder(12, np.array([[0.0, 0, 0], [500, 0, 0]]), 260.0)
    pos = np.arange(36, dtype=float).reshape(12, 3)
    hop = np.arange(12) - 1
    first = su.FromString(enc.labels(5, pos, hop))
    assert len(first.deletions) == 1 and first.deletions[0].type == 1
    msg = su.FromString(enc.labels(6, pos, hop))
    texts = {e.id: e.texts[0] for e in msg.entities}
    assert sorted(texts) == [f"label/{i:02d}" for i in range(12)]
    # No padding: a viewer draws the label's background as wide as the string.
    assert texts["label/00"].text == "0"
    assert texts["label/01"].text == "1 h0"
    assert texts["label/11"].text == "11 h10"
    t = texts["label/04"]
    assert t.billboard and not t.scale_invariant  # sized in metres, like the sphere under it
    assert t.font_size == pytest.approx(LABEL_HEIGHT_RD * 260.0)
    radius = 0.5 * ROBOT_DIAMETER_RD * 260.0
    assert (t.pose.position.y, t.pose.position.z) == (13.0, 14.0)
    # Screen-up in the layout's view is +x: the label's lower edge clears the sphere.
    assert t.pose.position.x - 0.5 * t.font_size > 12.0 + radius
    assert all(e.frame_id == "world" for e in msg.entities)


def test_labels_follow_their_robots_and_a_changed_hop_index() -> None:
    su = _scene_update()
    enc = SceneEncoder(3, np.array([[0.0, 0, 0], [500, 0, 0]]), 260.0)
    pos = np.zeros((3, 3))
    hop = np.array([-1, -1, -1])
    enc.labels(1, pos, hop)
    moved = su.FromString(enc.labels(2, pos + 100.0, hop))
    assert [e.texts[0].pose.position.y for e in moved.entities] == [100.0, 100.0, 100.0]
    hop[2] = 4
    changed = su.FromString(enc.labels(3, pos, hop))
    assert {e.id: e.texts[0].text for e in changed.entities} == {"label/0": "0", "label/1": "1",
                                                                 "label/2": "2 h4"}


def test_failed_robot_force_arrows_are_deleted_explicitly() -> None:
    su = _scene_update()
    enc = SceneEncoder(3, np.array([[0.0, 0, 0], [500, 0, 0]]), 260.0)
    pos = np.zeros((3, 3))
    f = np.array([[1.0, 0, 0], [0, 2.0, 0], [0, 0, 0]])
    alive = np.ones(3, dtype=bool)
    su.FromString(enc.forces(1, pos, f, f, f, alive))
    alive[1] = False
    msg = su.FromString(enc.forces(2, pos, f, f, f, alive))
    assert [d.id for d in msg.deletions] == ["force/1"]
    assert [e.id for e in msg.entities] == ["force/0", "force/2"]
    assert len(msg.entities[0].arrows) == 3
    end = su.FromString(enc.forces_deleted(3))
    assert [d.id for d in end.deletions] == ["force/0", "force/1", "force/2"]


def test_links_and_static_scene_decode_as_line_primitives() -> None:
    su = _scene_update()
    enc = SceneEncoder(3, np.array([[0.0, 0, 0], [500, 0, 0], [900, 100, 0]]), 260.0)
    pos = np.array([[0.0, 0, 0], [100, 0, 0], [200, 0, 0]])
    true = su.FromString(enc.true_links(1, pos, np.array([0, 1, 1, 2]), np.array([1, 0, 2, 1])))
    line = true.entities[0].lines[0]
    assert [(p.x, p.y) for p in line.points] == [(0.0, 0.0), (100.0, 0.0), (200.0, 0.0)]
    assert list(line.indices) == [0, 1, 1, 2]  # one segment per undirected pair
    believed = su.FromString(enc.believed_links(1, pos, np.array([2, 2]), np.array([0, 1])))
    assert list(believed.entities[0].lines[0].indices) == [2, 0, 2, 1]
    nothing = su.FromString(enc.believed_links(2, pos, np.zeros(0, np.int64), np.zeros(0, np.int64)))
    assert len(nothing.entities[0].lines[0].points) == 0
    static = su.FromString(enc.static(1))
    assert [e.id for e in static.entities] == ["path", "source", "destination"]
    assert len(static.entities[0].lines[0].points) == 3


def test_arrow_orientation_turns_the_x_axis_onto_each_direction() -> None:
    d = np.array([[1.0, 0, 0], [-2.0, 0, 0], [0, 3.0, 0], [1.0, 1.0, 1.0], [0, 0, -1.0], [0, 0, 0]])
    q = arrow_orientation(d)
    x, y, z, w = q.T
    # First column of the rotation matrix: the image of +x.
    img = np.stack((1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)), axis=1)
    norm = np.linalg.norm(d, axis=1)
    expect = np.where(norm[:, None] > 0, d / np.where(norm > 0, norm, 1)[:, None], [1.0, 0, 0])
    assert np.allclose(img, expect)


def test_robot_rows_decode_with_the_embedded_robot_states_schema() -> None:
    cls = _message_class(SCHEMA_DATA["netswarm.RobotStates"], "netswarm.RobotStates")
    rows = ROBOT_ROWS.empty(3)
    rows["id"] = [0, 1, 2]
    rows["x_m"] = [1.5, -2.5, 3.25]
    rows["hop_index"] = [-1, 0, 7]
    rows["arrived"] = [0, 1, 0]
    msg = cls.FromString(rows.tobytes())
    assert [r.id for r in msg.robots] == [0, 1, 2]
    assert [r.x_m for r in msg.robots] == [1.5, -2.5, 3.25]
    assert [r.hop_index for r in msg.robots] == [-1, 0, 7]
    assert [r.arrived for r in msg.robots] == [False, True, False]
    assert [f.name for f in msg.robots[0].DESCRIPTOR.fields] == [name for name, _ in ROBOT_FIELDS]


def test_obstacles_are_drawn_in_the_static_scene_with_their_shape_and_size() -> None:
    from netswarm.geometry.obstacles import Box, Cylinder, Obstacles, Sphere

    su = _scene_update()
    shapes = (Cylinder(np.array([5000.0, 0.0, 0.0]), 300.0),
              Sphere(np.array([1000.0, 50.0, 20.0]), 80.0),
              Box(np.array([2000.0, 0.0, 0.0]), np.array([100.0, 50.0, 25.0]), np.pi / 2))
    enc = SceneEncoder(2, np.array([[0.0, 0, 0], [9000, 0, 0]]), 260.0, Obstacles(shapes))
    static = su.FromString(enc.static(1))
    by_id = {e.id: e for e in static.entities}
    assert {"obstacle/0", "obstacle/1", "obstacle/2"} <= set(by_id)
    cyl = by_id["obstacle/0"].cylinders[0]
    assert (cyl.pose.position.x, cyl.size.x, cyl.size.y) == (5000.0, 600.0, 600.0)
    assert cyl.size.z > 0.0 and cyl.color.a > 0.0
    sph = by_id["obstacle/1"].spheres[0]
    assert (sph.pose.position.y, sph.size.z) == (50.0, 160.0)
    box = by_id["obstacle/2"].cubes[0]
    assert (box.size.x, box.size.y, box.size.z) == (200.0, 100.0, 50.0)
    assert np.isclose(box.pose.orientation.z, np.sin(np.pi / 4))
