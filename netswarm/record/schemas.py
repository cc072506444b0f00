"""netswarm's own log schemas (protobuf, package ``netswarm``), shared by the writer and the reader.

* ``netswarm.RobotStates`` on ``/robots/state`` — one message per control step; ``robots`` holds one
  fixed-layout row per robot (true and believed position, velocity, F_G, F_T, F_RS, the ratios, waypoint,
  role, hop index, arrival, odometer, own-table size and staleness), so Foxglove's Plot panel can pick a
  robot with ``/robots/state.robots[:]{id==3}.speed_mps``.
* ``netswarm.PacketBatch`` on ``/radio/packets`` — every HELLO sent, every delivery and every loss since
  the previous control step, as packed columns; each event keeps its own time (``*_t_s``).
* ``netswarm.TableBatch`` on ``/tables/changes`` — every neighbour-table entry added, refreshed or removed
  at this step (with the time each was heard or expired) and the tables' staleness.

Two metadata records name the run: ``netswarm.start`` (:data:`START_RECORD`), written first, holds what
identifies it (scenario, seed, version, command, epoch); ``netswarm`` (:data:`CLOSE_RECORD`), written at
close, repeats that and adds how the run ended (``complete``, ``end_reason``) and its metrics;
``netswarm.recovered`` (:data:`RECOVERY_RECORD`) is added by ``netswarm recover`` to a file it rebuilt.

Column numbers below are the protobuf field numbers; the descriptor set embedded in every file is built
from the same tables, so writer, reader and schema cannot disagree.
"""

from __future__ import annotations

from netswarm.record.pbwire import (
    TYPE_DOUBLE,
    TYPE_INT64,
    TYPE_MESSAGE,
    TYPE_SFIXED32,
    FieldDef,
    MessageDef,
    Row,
    RowField,
    descriptor_set,
    row_message_def,
)

__all__ = [
    "CLOSE_RECORD",
    "LOSS_REASONS",
    "MCAP_MAGIC",
    "PACKET_COLUMNS",
    "RECOVERY_RECORD",
    "ROBOT_ROW",
    "ROBOT_ROWS",
    "SCHEMA_DATA",
    "START_RECORD",
    "TABLE_COLUMNS",
]

ROBOT_FIELDS: tuple[tuple[str, str], ...] = (
    ("id", "sfixed32"),
    ("x_m", "double"), ("y_m", "double"), ("z_m", "double"),
    ("believed_x_m", "double"), ("believed_y_m", "double"), ("believed_z_m", "double"),
    ("vx_mps", "double"), ("vy_mps", "double"), ("vz_mps", "double"), ("speed_mps", "double"),
    ("fg_x", "double"), ("fg_y", "double"), ("fg_z", "double"),
    ("ft_x", "double"), ("ft_y", "double"), ("ft_z", "double"),
    ("frs_x", "double"), ("frs_y", "double"), ("frs_z", "double"),
    ("alpha_ratio", "double"), ("beta_ratio", "double"),
    ("next_waypoint", "sfixed32"), ("role", "sfixed32"), ("hop_index", "sfixed32"),
    ("arrived", "bool"), ("alive", "bool"), ("odometer_m", "double"),
    ("table_size", "sfixed32"), ("table_age_mean_s", "double"), ("table_age_max_s", "double"),
)
ROBOT_ROW = Row(tuple(RowField(name, i + 1, kind) for i, (name, kind) in enumerate(ROBOT_FIELDS)))
ROBOT_STATES_T, ROBOT_STATES_TRAVELLING, ROBOT_STATES_CONNECTED, ROBOT_STATES_ROBOTS = 1, 2, 3, 4
ROBOT_ROWS = ROBOT_ROW.repeated(ROBOT_STATES_ROBOTS)

# name -> (field number, numpy dtype of the packed column)
PACKET_COLUMNS: dict[str, tuple[int, str]] = {
    "hello_t_s": (2, "<f8"), "hello_sender": (3, "<i4"), "hello_seq": (4, "<i4"),
    "hello_sent_at_s": (5, "<f8"), "hello_x_m": (6, "<f8"), "hello_y_m": (7, "<f8"),
    "hello_z_m": (8, "<f8"), "hello_role": (9, "<i4"), "hello_hop_index": (10, "<i4"),
    "hello_arrived": (11, "<i4"), "hello_leader_seq": (12, "<i4"), "hello_delivered": (13, "<i4"),
    "delivery_receiver": (14, "<i4"), "delivery_sender": (15, "<i4"), "delivery_seq": (16, "<i4"),
    "delivery_sent_t_s": (17, "<f8"), "delivery_latency_s": (18, "<f8"),
    "delivery_distance_m": (19, "<f8"),
    "loss_t_s": (20, "<f8"), "loss_receiver": (21, "<i4"), "loss_sender": (22, "<i4"),
    "loss_seq": (23, "<i4"), "loss_reason": (24, "<i4"),
}
PACKET_T = 1
START_RECORD = "netswarm.start"  # metadata written first: what identifies the run
CLOSE_RECORD = "netswarm"  # metadata written at close: the identification plus how the run ended
RECOVERY_RECORD = "netswarm.recovered"  # added by netswarm recover: where the file came from, what was lost
MCAP_MAGIC = b"\x89MCAP0\r\n"
# loss_reason codes 0 .. 7 (new reasons only ever go at the end: old logs keep their meaning). Code 7,
# deferred, is a whole HELLO carrier sense gave up: its row's loss_receiver is -1.
LOSS_REASONS = ("out_of_range", "channel", "receiver_failed", "jammed", "half_duplex", "collision",
                "below_sinr", "deferred")

TABLE_COLUMNS: dict[str, tuple[int, str]] = {
    "added_owner": (2, "<i4"), "added_neighbour": (3, "<i4"), "added_heard_t_s": (4, "<f8"),
    "added_seq": (5, "<i4"),
    "refreshed_owner": (6, "<i4"), "refreshed_neighbour": (7, "<i4"), "refreshed_heard_t_s": (8, "<f8"),
    "refreshed_seq": (9, "<i4"),
    # expired_t_s is when the entry lapsed (heard + timeout); NaN for an entry dropped another way.
    "removed_owner": (10, "<i4"), "removed_neighbour": (11, "<i4"), "removed_expired_t_s": (12, "<f8"),
}
TABLE_T, TABLE_ENTRIES, TABLE_AGE_MEAN, TABLE_AGE_MAX = 1, 13, 14, 15

_TYPES = {"<f8": TYPE_DOUBLE, "<i4": TYPE_SFIXED32}


def _columns_def(name: str, t_number: int, columns: dict[str, tuple[int, str]],
                 extra: tuple[FieldDef, ...] = ()) -> MessageDef:
    fields = [FieldDef("t_s", t_number, TYPE_DOUBLE)]
    fields += [FieldDef(col, num, _TYPES[dt], repeated=True) for col, (num, dt) in columns.items()]
    return MessageDef(name, tuple(fields) + extra)


def _robot_states_def() -> MessageDef:
    return MessageDef("RobotStates", (
        FieldDef("t_s", ROBOT_STATES_T, TYPE_DOUBLE),
        FieldDef("travelling", ROBOT_STATES_TRAVELLING, 8),
        FieldDef("connected", ROBOT_STATES_CONNECTED, 8),
        FieldDef("robots", ROBOT_STATES_ROBOTS, TYPE_MESSAGE, repeated=True,
                 type_name=".netswarm.RobotState"),
    ))


def _schema(message: MessageDef, *extra: MessageDef) -> bytes:
    return descriptor_set("netswarm", f"netswarm/{message.name}.proto", (message, *extra))


SCHEMA_DATA: dict[str, bytes] = {
    "netswarm.RobotStates": _schema(_robot_states_def(), row_message_def("RobotState", ROBOT_ROW)),
    "netswarm.PacketBatch": _schema(_columns_def("PacketBatch", PACKET_T, PACKET_COLUMNS)),
    "netswarm.TableBatch": _schema(_columns_def("TableBatch", TABLE_T, TABLE_COLUMNS, (
        FieldDef("entries", TABLE_ENTRIES, TYPE_INT64),
        FieldDef("age_mean_s", TABLE_AGE_MEAN, TYPE_DOUBLE),
        FieldDef("age_max_s", TABLE_AGE_MAX, TYPE_DOUBLE),
    ))),
}
