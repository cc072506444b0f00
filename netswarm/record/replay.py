"""Reading a netswarm MCAP back: the run's metrics recomputed from the log alone, and a file summary.

:func:`metrics_from_log` replays the logged control steps through the same
:class:`netswarm.metrics.MetricsAccumulator` the simulation used, with the same arrays rebuilt from the
log: true positions and liveness from ``/robots/state``, the true Rc-graph and the closest approach from
the medium's own pair function over those positions (radius from the ``start`` event), the neighbour
tables from ``/tables/changes`` (every entry added, refreshed and removed, with the time it was heard),
and the channel counters from every HELLO, delivery and loss in ``/radio/packets``, summed in the order
the medium summed them. The run's end metrics stored in the file are never read, so comparing the two is
a real check of the log.

A log that stops before the run's end (no ``end`` event: interrupted, or killed and recovered) gives the
metrics of its recorded part, and :data:`UNKNOWN_BEFORE_END` — what only the end decides, such as
arrivals and T — is undefined (``None`` in :meth:`LogMetrics.as_dict`). :func:`read_metadata` takes the
closing ``netswarm`` record, or for a file that never got one the ``netswarm.start`` record, marked
``complete = false``.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import make_reader
from numpy.typing import NDArray

from netswarm.config import ConstantLatency, Scenario, StartRule, Strategy, parse_scenario
from netswarm.geometry.paths import build_path
from netswarm.metrics import RunMetrics
from netswarm.metrics.observer import RunMetricsObserver, StepFacts
from netswarm.radio.counters import ChannelCounters
from netswarm.radio.packets import Role
from netswarm.radio.pairs import candidate_pairs
from netswarm.record.errors import LogError
from netswarm.record.pbwire import I64, LEN, VARINT, decode_fields, read_rows
from netswarm.record.schemas import (
    CLOSE_RECORD,
    MCAP_MAGIC,
    PACKET_COLUMNS,
    RECOVERY_RECORD,
    ROBOT_ROWS,
    ROBOT_STATES_CONNECTED,
    ROBOT_STATES_ROBOTS,
    ROBOT_STATES_T,
    ROBOT_STATES_TRAVELLING,
    START_RECORD,
    TABLE_COLUMNS,
)

__all__ = ["UNKNOWN_BEFORE_END", "LogInfo", "LogMetrics", "info", "metrics_from_log", "read_metadata"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


def _reason(path: Path, err: Exception) -> str:
    """Why the reader gave up, never empty: some of its errors carry no message (``EndOfFile()``)."""
    try:
        size = path.stat().st_size
    except OSError:
        size = -1
    if size == 0:
        return "the file is empty"
    text = str(err).strip()
    if isinstance(err, EOFError) or type(err).__name__ == "EndOfFile":
        return f"it ends early, after {size} bytes" + (f": {text}" if text else "")
    return text or type(err).__name__


def read_metadata(path: Path) -> dict[str, str]:
    """The run's netswarm metadata: the closing record, or else the start record marked incomplete.

    A file cut short (killed, then ``netswarm recover``-ed) has only the ``netswarm.start`` record;
    its metadata is that identification with ``complete = false`` and an ``end_reason`` saying so.
    """
    found: dict[str, dict[str, str]] = {}
    try:
        with path.open("rb") as fh:
            for record in make_reader(fh).iter_metadata():
                if record.name in (CLOSE_RECORD, START_RECORD, RECOVERY_RECORD):
                    found.setdefault(record.name, dict(record.metadata))
    except OSError as err:
        raise LogError(f"{path}: cannot read ({err.strerror})") from None
    except Exception as err:  # the mcap reader raises its own error types for corrupt files
        raise LogError(
            f"{path}: not a readable MCAP file ({_reason(path, err)}){_recover_hint(path)}") from None
    if CLOSE_RECORD in found:
        return found[CLOSE_RECORD]
    if START_RECORD in found:
        recovered = found.get(RECOVERY_RECORD)
        how = f"; recovered from {recovered.get('source')}" if recovered else ""
        return {**found[START_RECORD], "complete": "false",
                "end_reason": f"cut short: the recording was never closed (killed?){how}"}
    raise LogError(f"{path}: no netswarm metadata (not written by netswarm run --mcap?)")


def _recover_hint(path: Path) -> str:
    """A pointer to ``netswarm recover`` when ``path`` starts like an MCAP but cannot be opened."""
    try:
        with path.open("rb") as fh:
            head = fh.read(len(MCAP_MAGIC))
    except OSError:
        return ""
    if head != MCAP_MAGIC:
        return ""
    return f"; if the recording was cut short, `netswarm recover {path}` makes it readable"


def _columns(buf: bytes, spec: dict[str, tuple[int, str]]) -> tuple[float, dict[str, NDArray[Any]]]:
    by_number = {num: (name, dt) for name, (num, dt) in spec.items()}
    out: dict[str, NDArray[Any]] = {name: np.zeros(0, dtype=dt) for name, (_, dt) in spec.items()}
    t_s = 0.0
    for number, wire, start, end in decode_fields(buf):
        if number == 1 and wire == I64:
            t_s = float(np.frombuffer(buf, "<f8", 1, start)[0])
        elif wire == LEN and number in by_number:
            name, dt = by_number[number]
            out[name] = np.frombuffer(buf, dtype=dt, count=(end - start) // np.dtype(dt).itemsize,
                                      offset=start)
    return t_s, out


@dataclass
class _State:
    t_s: float
    travelling: bool
    connected: bool
    rows: NDArray[np.void]


def _state(buf: bytes, n: int) -> _State:
    t_s, travelling, connected, rows_at = 0.0, False, False, -1
    for number, wire, start, end in decode_fields(buf, stop_at=ROBOT_STATES_ROBOTS):
        if wire == -1:
            rows_at = start
        elif number == ROBOT_STATES_T and wire == I64:
            t_s = float(np.frombuffer(buf, "<f8", 1, start)[0])
        elif number == ROBOT_STATES_TRAVELLING and wire == VARINT:
            travelling = bool(end)
        elif number == ROBOT_STATES_CONNECTED and wire == VARINT:
            connected = bool(end)
    if rows_at < 0:
        raise LogError("robot state message without robots")
    return _State(t_s, travelling, connected, read_rows(buf, rows_at, ROBOT_ROWS, n))


class _Tables:
    """All neighbour tables rebuilt from their logged changes: sorted keys and the time each was heard."""

    def __init__(self, n: int) -> None:
        self.n = n
        self.keys = np.zeros(0, dtype=np.int64)
        self.heard = np.zeros(0)

    def apply(self, c: dict[str, NDArray[Any]]) -> None:
        n = self.n
        if c["removed_owner"].shape[0]:
            gone = c["removed_owner"].astype(np.int64) * n + c["removed_neighbour"]
            keep = ~np.isin(self.keys, gone, assume_unique=True)
            self.keys, self.heard = self.keys[keep], self.heard[keep]
        if c["refreshed_owner"].shape[0]:
            k = c["refreshed_owner"].astype(np.int64) * n + c["refreshed_neighbour"]
            self.heard[np.searchsorted(self.keys, k)] = c["refreshed_heard_t_s"]
        if c["added_owner"].shape[0]:
            k = c["added_owner"].astype(np.int64) * n + c["added_neighbour"]
            keys = np.concatenate((self.keys, k))
            heard = np.concatenate((self.heard, c["added_heard_t_s"]))
            order = np.argsort(keys, kind="stable")
            self.keys, self.heard = keys[order], heard[order]


class _Channel:
    """The medium's counters, re-summed from the logged packets in the medium's order."""

    def __init__(self, constant_latency: bool) -> None:
        self.c = ChannelCounters()
        self.constant = constant_latency
        # Receptions in flight: arrival time, latency, and the medium's late-sum contribution, per
        # scheduled event (a broadcast at constant latency, a receiver otherwise), with its receptions.
        self._due: list[tuple[NDArray[Any], NDArray[Any], NDArray[Any], NDArray[Any]]] = []

    def settle(self, t_s: float, *, final: bool = False) -> None:
        """Receptions due by the control step at ``t_s`` arrived within the run (the run ends no earlier);
        with ``final``, ``t_s`` is the run's last step and those due later are late, as the medium has it."""
        if not self._due:
            return
        due, lat, contrib, count = (np.concatenate(cols) for cols in zip(*self._due, strict=True))
        now = due <= t_s
        if now.any():
            self.c.latency_max_s = max(self.c.latency_max_s, float(lat[now].max()))
        if final:
            self.c.settle_late(contrib[~now].tolist(), int(count[~now].sum()))
            self._due = []
        else:
            self._due = [(due[~now], lat[~now], contrib[~now], count[~now])] if not now.all() else []

    def apply(self, p: dict[str, NDArray[Any]]) -> None:
        c = self.c
        c.sent += int(p["hello_t_s"].shape[0])
        reason = p["loss_reason"]
        lost_channel = int(np.count_nonzero(reason == 1))
        lost_failed = int(np.count_nonzero(reason == 2))
        lost_jammed = int(np.count_nonzero(reason == 3))
        lost_half_duplex = int(np.count_nonzero(reason == 4))
        lost_collision = int(np.count_nonzero(reason == 5))
        lost_below_sinr = int(np.count_nonzero(reason == 6))
        c.deferred += int(np.count_nonzero(reason == 7))  # whole HELLOs, never in range of anyone
        c.near_out_of_range += int(np.count_nonzero(reason == 0))
        counts = p["hello_delivered"].astype(np.int64)
        lat = p["delivery_latency_s"]
        c.delivered += int(lat.shape[0])
        c.lost_channel += lost_channel
        c.lost_receiver_failed += lost_failed
        c.lost_jammed += lost_jammed
        c.lost_half_duplex += lost_half_duplex
        c.lost_collision += lost_collision
        c.lost_below_sinr += lost_below_sinr
        c.in_range += (int(lat.shape[0]) + lost_channel + lost_failed + lost_jammed + lost_half_duplex
                       + lost_collision + lost_below_sinr)
        if lat.shape[0] == 0:
            return
        nz = counts[counts > 0]
        starts = np.concatenate(([0], np.cumsum(nz)[:-1]))
        if self.constant:
            # Medium: latency_sum_s += delay * n for each broadcast.
            sums = lat[starts] * nz
            sent = p["hello_t_s"][counts > 0]
            self._due.append((sent + lat[starts], lat[starts], sums, nz))
        else:
            sent = np.repeat(p["hello_t_s"][counts > 0], nz)
            self._due.append((sent + lat, lat, lat.copy(), np.ones(lat.shape[0], dtype=np.int64)))
            # Medium: latency_sum_s += float(delays.sum()). numpy's sum associates as a0 + (a1 + ...),
            # which reduceat matches only for one or two values; longer groups are summed the same way
            # the medium did, one by one.
            sums = np.add.reduceat(lat, starts)
            for j in np.flatnonzero(nz >= 3).tolist():
                sums[j] = lat[starts[j]:starts[j] + nz[j]].sum()
        total = c.latency_sum_s
        for v in sums.tolist():
            total += v
        c.latency_sum_s = total


# What a log that stops before the run's end (no ``end`` event: interrupted, killed) cannot know: how
# the run came out. These are ``None`` in :meth:`LogMetrics.as_dict` (NaN in ``metrics`` where a float).
UNKNOWN_BEFORE_END: tuple[str, ...] = (
    "arrived_fraction", "travel_time_s", "completion_time_s", "travel_distance_m", "travel_efficiency",
    "travel_variance_index", "member_loss", "false_arrivals", "final_neighbour_deviation_mean_m",
    "lost_leader_final", "timed_out",
)


@dataclass
class LogMetrics:
    metrics: RunMetrics
    counters: ChannelCounters
    metadata: dict[str, str]
    complete: bool
    steps: int
    # Metrics the log cannot determine (UNKNOWN_BEFORE_END when it stops before the run's end).
    unknown: tuple[str, ...] = ()
    recorded_until_s: float = math.nan  # time of the last logged control step

    def as_dict(self) -> dict[str, Any]:
        """The metrics, with ``None`` for each one the log cannot determine."""
        out = self.metrics.as_dict()
        out.update(dict.fromkeys(self.unknown))
        return out


def _messages(path: Path, topics: list[str]) -> Iterator[tuple[str, bytes]]:
    with path.open("rb") as fh:
        for _, channel, message in make_reader(fh).iter_messages(topics=topics, log_time_order=True):
            yield channel.topic, message.data


class _StepEvents:
    """A control step's election rounds and walk events, logged before its robot states, handed to the
    metrics observer when that step's states arrive — in the order the run handed them over."""

    def __init__(self, sc: Scenario) -> None:
        self.election = sc.leader.strategy is Strategy.LEADERLESS and bool(sc.obstacles.shapes)
        self.claims = 0
        self.released = False
        self.walks: list[tuple[str, dict[str, Any]]] = []

    def event(self, kind: str, d: dict[str, Any]) -> None:
        if kind == "claim":
            self.claims += 1
        elif kind == "release" and d.get("was_leader"):
            self.released = True
        elif kind in ("walk_hit", "walk_resume"):
            self.walks.append((kind, d))

    def apply(self, observer: RunMetricsObserver, t_s: float, role: IntArray, alive: BoolArray,
              odometer_m: FloatArray) -> None:
        if self.election:
            observer.observe_election(t_s, claimed=self.claims, role=role, alive=alive,
                                      released=self.released)
        for kind, d in self.walks:
            if kind == "walk_hit":
                observer.on_hit(int(d["robot"]), int(d["obstacle"]), np.array(d["point"]), odometer_m)
            else:
                observer.on_resume(int(d["robot"]), np.array(d["point"]), np.array(d["along"]), odometer_m)
        self.claims, self.released, self.walks = 0, False, []


def metrics_from_log(path: Path) -> LogMetrics:
    """Every RunMetrics field of the run recorded in ``path``, from its messages alone: the log's steps
    and events fed to the same :class:`~netswarm.metrics.observer.RunMetricsObserver` the run fed."""
    meta = read_metadata(path)
    sc: Scenario = parse_scenario(json.loads(meta["scenario_json"]))
    n, rc = sc.swarm.n_robots, sc.radio.range_m
    sc_path = build_path(sc.path)
    observer: RunMetricsObserver | None = None
    tables = _Tables(n)
    channel = _Channel(isinstance(sc.radio.latency, ConstantLatency))
    pair_radius = float("nan")
    travel_start_s, init_bic = float("nan"), False
    skew_s = float("nan")
    arrival_s = np.full(n, np.nan)
    last: _State | None = None
    last_links: tuple[IntArray, IntArray] | None = None
    start_pos = np.zeros((n, 3))
    steps = 0
    ended = False
    pending = _StepEvents(sc)
    for topic, data in _messages(path, ["/events", "/radio/packets", "/tables/changes", "/robots/state"]):
        if topic == "/radio/packets":
            channel.apply(_columns(data, PACKET_COLUMNS)[1])
        elif topic == "/tables/changes":
            tables.apply(_columns(data, TABLE_COLUMNS)[1])
        elif topic == "/events":
            ev = json.loads(data)
            kind, d = ev["kind"], ev["data"]
            if kind == "start":
                pair_radius = float(d["pair_radius_m"])
            elif kind == "travel_start":
                travel_start_s, init_bic = float(ev["t_s"]), bool(d["biconnected"])
            elif kind == "all_started":
                skew_s = float(d["skew_s"])
            elif kind == "arrived":
                arrival_s[int(d["robot"])] = float(d["travel_time_s"])
            elif kind == "end":
                ended = True
            else:
                pending.event(kind, d)
        else:
            st = _state(data, n)
            channel.settle(st.t_s)
            rows = st.rows
            role = rows["role"].astype(np.int64)
            if observer is None:
                leaders = np.flatnonzero(role == int(Role.LEADER))
                fixed = sc.leader.strategy is not Strategy.LEADERLESS and leaders.shape[0] > 0
                observer = RunMetricsObserver(sc, sc_path, int(leaders[0]) if fixed else -1)
            steps += 1
            pos = np.stack((rows["x_m"], rows["y_m"], rows["z_m"]), axis=1)
            vel = np.stack((rows["vx_mps"], rows["vy_mps"], rows["vz_mps"]), axis=1)
            alive = rows["alive"].astype(bool)
            odometer = np.array(rows["odometer_m"])
            pairs = candidate_pairs(pos, vel, st.t_s, pair_radius)
            src, dst, dist = pairs.true_pairs(rc)
            if st.travelling:
                pending.apply(observer, st.t_s, role, alive, odometer)
            observer.observe(StepFacts(
                t_s=st.t_s, travelling=st.travelling, position=pos, velocity=vel, alive=alive,
                arrived=rows["arrived"].astype(bool), hop_index=rows["hop_index"].astype(np.int64),
                role=role, odometer_m=odometer, src=src, dst=dst, dist=dist, near_dist=np.sqrt(pairs.a),
                table_keys=tables.keys, table_heard_s=tables.heard))
            if not st.travelling:
                start_pos = pos  # the last untravelled step is the one travel started at
            last, last_links = st, (src, dst)
    if last is None or observer is None or last_links is None:
        raise LogError(f"{path}: no control steps recorded")
    channel.settle(last.t_s, final=True)
    if sc.run.start is StartRule.ORACLE and not math.isnan(travel_start_s):
        skew_s = 0.0  # the oracle starts everyone at once and logs no all_started event
    rows = last.rows
    alive = rows["alive"].astype(bool)
    all_done = last.travelling and bool((rows["arrived"].astype(bool) | ~alive).all())
    metrics = observer.fold(
        alive=alive, src=last_links[0], dst=last_links[1],
        position=np.stack((rows["x_m"], rows["y_m"], rows["z_m"]), axis=1),
        odometer_m=np.array(rows["odometer_m"]), start_position=start_pos, init_time_s=travel_start_s,
        init_biconnected=init_bic, arrival_s=arrival_s, counters=channel.c, sim_time_s=last.t_s,
        timed_out=not all_done, start_skew_s=skew_s)
    unknown: tuple[str, ...] = ()
    if not ended:
        # The log stops before the run did: what the run came to (arrivals, T, state at the end) is not
        # in it. The rest covers the recorded part.
        unknown = UNKNOWN_BEFORE_END
        floats = {f.name for f in fields(RunMetrics) if f.type in ("float", float)}
        nans: dict[str, Any] = {k: math.nan for k in unknown if k in floats}
        metrics = replace(metrics, **nans)
    return LogMetrics(metrics, channel.c, meta, meta.get("complete") == "true", steps, unknown, last.t_s)


# ------------------------------------------------------------------------------------ info
@dataclass
class LogInfo:
    path: Path
    size_bytes: int
    start_ns: int
    end_ns: int
    topics: dict[str, tuple[str, int]] = field(default_factory=dict)  # topic -> (schema, messages)
    metadata: dict[str, str] = field(default_factory=dict)

    @property
    def duration_s(self) -> float:
        return (self.end_ns - self.start_ns) / 1e9


def info(path: Path) -> LogInfo:
    """Topics, schema names, message counts, time span and the netswarm metadata of ``path``."""
    meta = read_metadata(path)
    with path.open("rb") as fh:
        summary = make_reader(fh).get_summary()
    if summary is None or summary.statistics is None:
        raise LogError(f"{path}: no summary section")
    stats = summary.statistics
    counts: Counter[int] = Counter(stats.channel_message_counts)
    topics: dict[str, tuple[str, int]] = {}
    for cid, ch in sorted(summary.channels.items(), key=lambda kv: kv[1].topic):
        schema = summary.schemas.get(ch.schema_id)
        topics[ch.topic] = (schema.name if schema is not None else "", counts[cid])
    return LogInfo(path, path.stat().st_size, stats.message_start_time, stats.message_end_time, topics,
                   meta)


def format_info(li: LogInfo) -> str:
    m = li.metadata
    epoch = int(m.get("epoch_ns", "0"))
    lines = [
        f"file        {li.path}  ({li.size_bytes:,} bytes)",
        f"complete    {m.get('complete')}  ({m.get('end_reason')})",
        f"run         {m.get('scenario_name')}  seed {m.get('seed')}  netswarm {m.get('version')}",
        f"command     {' '.join(json.loads(m.get('command', '[]')))}",
        f"sim time    {(li.start_ns - epoch) / 1e9:.3f} .. {(li.end_ns - epoch) / 1e9:.3f} s"
        f"  ({li.duration_s:.3f} s; log time = epoch {epoch} ns + sim time)",
        "topics",
    ]
    width = max((len(t) for t in li.topics), default=10)
    for topic, (schema, count) in li.topics.items():
        lines.append(f"  {topic:<{width}}  {count:>9,d}  {schema}")
    lines.append(f"  {'total':<{width}}  {sum(c for _, c in li.topics.values()):>9,d}")
    lines.append("scenario (TOML)")
    lines += ["  " + ln for ln in m.get("scenario_toml", "").rstrip().splitlines()]
    return "\n".join(lines)
