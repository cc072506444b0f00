"""The MCAP recorder: every event of a run, written with foxglove-sdk so Foxglove opens the file as is.

Time. Log time is simulation time in integer nanoseconds from a fixed epoch, ``EPOCH_NS`` (2000-01-01
UTC), recorded in the file's metadata; seconds become nanoseconds only here (:func:`to_ns`). Messages
are written in time order: packet events are batched per control step and stamped with that step's time,
and every event inside a batch keeps its own time.

Topics. ``/robots/state`` (netswarm.RobotStates), ``/radio/packets`` (netswarm.PacketBatch),
``/tables/changes`` (netswarm.TableBatch) — see :mod:`netswarm.record.schemas`; ``/swarm/summary``
(JSON: connectivity, delivery ratio, travel progress, speeds, staleness, one message per step, for
plots); ``/events`` (JSON run events: start, travel_start, arrived, end with the metrics); ``/log``
(foxglove.Log) and ``/log/history`` (JSON: the log up to each new line, for viewing after a seek; see
:class:`netswarm.record.streams.LogHistory`);
``/tf`` (foxglove.FrameTransform ``world`` -> ``swarm``, the swarm's centroid) and the
``foxglove.SceneUpdate`` topics of :mod:`netswarm.record.scene`, at ``scene_rate_hz`` of sim time.

The file. Its first record after the header is the ``netswarm.start`` metadata (what identifies the run:
scenario, seed, version, command, epoch), flushed to disk at once; the ``netswarm`` metadata written at
close repeats it and adds how the run ended. It is written under a temporary name in the target
directory and renamed into place when the run finishes. If the run raises or is interrupted, the file is
finished (so it stays a valid MCAP), its metadata says ``complete = false`` with the reason, and it is
kept as ``<stem>.incomplete.mcap`` next to the target, so the target name only ever holds a complete run;
SIGINT and SIGTERM arriving while the file is finished are held until it is. A process killed outright
leaves the temporary file, which :mod:`netswarm.record.recover` makes readable. If the disk fills or a
write fails, the temporary file is removed and :class:`RecordingError` is raised, and the SDK's own log
record of the failure is dropped, so the one-line error is all a user sees. Nothing accumulates per
event in memory: buffers hold one control step.

Live. With a :class:`LiveOptions`, the same channels are served over the Foxglove WebSocket protocol
and the run is paced at ``speed`` x real time. foxglove-sdk's server listens on a free loopback port
behind a :class:`netswarm.record.live_bridge.SubprotocolBridge` on the asked address (127.0.0.1:8765
unless told otherwise), which lets clients of either subprotocol name in (``foxglove.sdk.v1``: Foxglove
with the SDK; ``foxglove.websocket.v1``: Lichtblick and older Foxglove).
"""

from __future__ import annotations

import contextlib
import json
import logging
import math
import os
import signal
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any

import foxglove
import numpy as np
from foxglove.channels import FrameTransformChannel, LogChannel, SceneUpdateChannel
from foxglove.mcap import MCAPCompression, MCAPWriteOptions
from foxglove.messages import FrameTransform, Log, LogLevel, Quaternion, Timestamp, Vector3
from numpy.typing import NDArray

from netswarm.config import Scenario
from netswarm.geometry.obstacles import obstacles_from_config
from netswarm.geometry.paths import build_path
from netswarm.outputs import new_file_mode
from netswarm.plugins import installed_plugins
from netswarm.protocol.neighbours import TableChanges
from netswarm.radio.medium import MediumObserver
from netswarm.record.errors import RecordingError
from netswarm.record.live_bridge import SubprotocolBridge
from netswarm.record.pbwire import enc_bool, enc_double, enc_packed, enc_varint_field
from netswarm.record.recorder import StepSnapshot
from netswarm.record.scene import SceneEncoder
from netswarm.record.schemas import (
    CLOSE_RECORD,
    LOSS_REASONS,
    ROBOT_ROWS,
    ROBOT_STATES_CONNECTED,
    ROBOT_STATES_T,
    ROBOT_STATES_TRAVELLING,
    SCHEMA_DATA,
    START_RECORD,
    TABLE_AGE_MAX,
    TABLE_AGE_MEAN,
    TABLE_COLUMNS,
    TABLE_ENTRIES,
    TABLE_T,
)
from netswarm.record.streams import GuardedFile, LogHistory, PacketLog, json_safe, scenario_toml
from netswarm.version import __version__

__all__ = ["EPOCH_NS", "LiveOptions", "McapRecorder", "RecordingError", "incomplete_path", "to_ns"]

EPOCH_NS = 946_684_800 * 1_000_000_000  # 2000-01-01T00:00:00Z: fixed, so equal runs give equal files
SCHEMA_VERSION = "1"
STATIC_RESEND_S = 30.0  # sim seconds between resends of the path and source/destination markers
CHUNK_BYTES = 4 << 20  # uncompressed bytes per MCAP chunk: big enough for the zstd workers to share
COMPRESSION_THREADS = 2  # zstd workers per chunk
FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]



def to_ns(t_s: float) -> int:
    """Log time of simulation time ``t_s``: the fixed epoch plus whole nanoseconds."""
    return EPOCH_NS + round(t_s * 1e9)


@dataclass(frozen=True)
class LiveOptions:
    host: str = "127.0.0.1"
    port: int = 8765  # 0: any free port (see McapRecorder.live_port)
    speed: float = 1.0  # sim seconds per wall second; <= 0 runs unpaced


def incomplete_path(target: Path) -> Path:
    """Where an interrupted run's file is kept: ``run.mcap`` -> ``run.incomplete.mcap``."""
    return target.with_name(f"{target.stem}.incomplete{target.suffix or '.mcap'}")


class McapRecorder:
    """A :class:`netswarm.record.recorder.Recorder` that writes an MCAP file and/or serves a live view.

    Use as a context manager around :func:`netswarm.sim.run`; leaving the block normally completes the
    file, leaving it by an exception keeps it as incomplete (see the module docstring).
    """

    def __init__(self, scenario: Scenario, seed: int, *, path: Path | None = None,
                 scene_rate_hz: float = 2.0, command: list[str] | None = None,
                 live: LiveOptions | None = None) -> None:
        if path is None and live is None:
            raise ValueError("McapRecorder needs a path, a live view, or both")
        self.scenario = scenario
        self.seed = seed
        self.n = scenario.swarm.n_robots
        self.target = Path(path) if path is not None else None
        self.command = list(sys.argv if command is None else command)
        self.scene_period_s = 1.0 / scene_rate_hz if scene_rate_hz > 0 else math.inf
        self.scene_rate_hz = scene_rate_hz
        self.live = live
        self.ctx = foxglove.Context()
        self._tmp: Path | None = None
        self._quiet: _SdkWriteFailureFilter | None = None
        self._file: GuardedFile | None = None
        self._writer: Any = None
        self._server: Any = None
        self._bridge: SubprotocolBridge | None = None
        self._live_port: int | None = None
        self.final_path: Path | None = None
        self._closed = False
        try:
            if self.target is not None:
                self._open_file(self.target)
            self._channels()
            if live is not None:
                try:
                    # The user's address is the bridge's; the SDK server sits behind it on loopback.
                    self._bridge = SubprotocolBridge(live.host, live.port, backend_port=0)
                    self._server = foxglove.start_server(name="netswarm", host="127.0.0.1", port=0,
                                                         context=self.ctx)
                except (OSError, OverflowError, RuntimeError) as err:  # address in use, unknown host, ...
                    detail = getattr(err, "strerror", None) or str(err)
                    raise RecordingError(f"--live: cannot serve on {live.host}:{live.port} ({detail})",
                                         True) from None
                self._bridge.backend_port = int(self._server.port)
                self._bridge.start()
                self._live_port = self._bridge.port
        except BaseException:  # nothing is left behind by a recorder that never started (Ctrl-C too)
            self.abandon()
            raise
        self._packets = PacketLog()
        self._log_history = LogHistory()
        self._log_history_last: bytes | None = None
        self._rows = ROBOT_ROWS.empty(self.n)
        self._rows["id"] = np.arange(self.n)
        self._prev_keys = np.zeros(0, dtype=np.int64)
        self._prev_seq = np.zeros(0, dtype=np.int64)
        self._expired_keys = np.zeros(0, dtype=np.int64)
        self._expired_at = np.zeros(0)
        self._next_scene_s = 0.0
        self._next_static_s = 0.0
        self._last_ns = EPOCH_NS
        self._waypoints = build_path(scenario.path).waypoints
        self._scene = SceneEncoder(self.n, self._waypoints, scenario.motion.desired_distance_m,
                                   obstacles_from_config(scenario.obstacles.shapes))
        self._wall0 = time.perf_counter()
        self.pair_radius_m = float("nan")
        self.end_metrics: dict[str, Any] | None = None
        self.messages = 0

    # -------------------------------------------------------------------------------- setup
    def _open_file(self, target: Path) -> None:
        parent = target.parent
        if not parent.is_dir():
            raise RecordingError(f"--mcap: directory {parent} does not exist", True)
        if target.is_dir():
            raise RecordingError(f"--mcap: {target} is a directory", True)
        try:
            fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=parent)
        except OSError as err:
            raise RecordingError(f"--mcap: cannot write in {parent} ({err.strerror})", True) from None
        self._tmp = Path(tmp)
        # mkstemp creates the file 0600; give the log the permissions any new file would get.
        os.chmod(tmp, new_file_mode())
        self._file = GuardedFile(os.fdopen(fd, "wb"))
        self._quiet = _SdkWriteFailureFilter(self._file)
        logging.getLogger(_SDK_LOGGER).addFilter(self._quiet)
        # zstd level 1: at N = 1000 compression is most of the logging cost, and level 1 measured
        # 15x -> 28x real time against level 3, for ~9 % larger files. The writer compresses a full
        # chunk inside the log() call that fills it, so one worker thread buys nothing; two workers on
        # 4 MiB chunks took a 60 s run's messages in 0.19-0.23 s against 0.27-0.36 s.
        # zstd's output does not depend on the number of workers: the same run, the same file.
        options = MCAPWriteOptions(compression=MCAPCompression.Zstd, profile="", compression_level=1,
                                   compression_threads=COMPRESSION_THREADS, chunk_size=CHUNK_BYTES)
        self._writer = foxglove.open_mcap(self._file, context=self.ctx, writer_options=options)
        # What identifies the run goes first and straight to disk: a file cut short by a crash still
        # names its scenario, seed and version once recovered (``netswarm recover``).
        try:
            self._writer.write_metadata(START_RECORD, self.identification())
            self._writer.flush()
        except (OSError, RuntimeError) as err:
            cause: BaseException = self._file.error or err
            self.abandon()
            raise RecordingError(f"--mcap: write failed ({getattr(cause, 'strerror', None) or cause})",
                                 bad_input=False) from None

    def _channels(self) -> None:
        ctx = self.ctx

        def proto(topic: str, name: str, data: bytes) -> foxglove.Channel:
            return foxglove.Channel(topic, message_encoding="protobuf", context=ctx,
                                    schema=foxglove.Schema(name=name, encoding="protobuf", data=data))

        self.ch_state = proto("/robots/state", "netswarm.RobotStates", SCHEMA_DATA["netswarm.RobotStates"])
        self.ch_packets = proto("/radio/packets", "netswarm.PacketBatch",
                                SCHEMA_DATA["netswarm.PacketBatch"])
        self.ch_tables = proto("/tables/changes", "netswarm.TableBatch", SCHEMA_DATA["netswarm.TableBatch"])
        self.ch_summary = foxglove.Channel("/swarm/summary", context=ctx, schema=_SUMMARY_SCHEMA)
        self.ch_events = foxglove.Channel("/events", context=ctx, schema=_EVENT_SCHEMA)
        self.ch_log = LogChannel("/log", context=ctx)
        self.ch_log_history = foxglove.Channel("/log/history", context=ctx, schema=_LOG_HISTORY_SCHEMA)
        self.ch_tf = FrameTransformChannel("/tf", context=ctx)
        # The scene topics carry SceneUpdate bytes encoded by netswarm.record.scene against the SDK's
        # own foxglove.SceneUpdate schema, taken from a throwaway typed channel.
        scratch = foxglove.Context()
        su_schema = SceneUpdateChannel("/schema", context=scratch).schema()
        assert su_schema is not None
        self.ch_scene = {
            key: foxglove.Channel(topic, message_encoding="protobuf", schema=su_schema, context=ctx)
            for key, topic in (("robots", "/scene/robots"), ("labels", "/scene/labels"),
                               ("forces", "/scene/forces"),
                               ("believed", "/scene/links/believed"), ("true", "/scene/links/true"),
                               ("static", "/scene/static"))
        }

    @property
    def live_port(self) -> int | None:
        return self._live_port

    # -------------------------------------------------------------------------------- output
    def _emit(self, channel: Any, data: bytes, t_ns: int) -> None:
        # Time order across topics: nothing is ever stamped before what was already written.
        t_ns = max(t_ns, self._last_ns)
        self._last_ns = t_ns
        # BaseChannel.log directly: Channel.log's encoding checks cost more than the write itself here.
        channel.base.log(data, t_ns)
        self.messages += 1
        if self._file is not None and self._file.error is not None:
            raise RecordingError(f"--mcap: write failed ({self._file.error.strerror or self._file.error})",
                                 bad_input=False)

    def _emit_json(self, channel: Any, obj: dict[str, Any], t_ns: int) -> None:
        self._emit(channel, json.dumps(json_safe(obj), separators=(",", ":")).encode(), t_ns)

    def _log_line(self, t_s: float, level: LogLevel, text: str) -> None:
        t_ns = max(to_ns(t_s), self._last_ns)
        sec, nsec = divmod(t_ns, 1_000_000_000)
        self._last_ns = t_ns
        self.ch_log.log(Log(timestamp=Timestamp(sec=sec, nsec=nsec), level=level, message=text,
                            name="netswarm"), log_time=t_ns)
        self.messages += 1
        self._log_history_last = self._log_history.add(t_s, text)
        self._emit(self.ch_log_history, self._log_history_last, t_ns)

    # -------------------------------------------------------------------------------- Recorder
    def medium_observer(self) -> MediumObserver | None:
        return self._packets

    def wants_steps(self) -> bool:
        return True

    def on_run_event(self, t_s: float, kind: str, data: dict[str, Any]) -> None:
        t_ns = to_ns(t_s)
        if kind == "start":
            self.pair_radius_m = float(data.get("pair_radius_m", float("nan")))
        if kind == "end":
            # HELLOs after the last control step belong to the run: flush them before the summary.
            self._emit(self.ch_packets, self._packets.encode(t_s), t_ns)
            self.end_metrics = dict(data)
            if self.scene_period_s < math.inf:
                self._emit(self.ch_scene["forces"], self._scene.forces_deleted(t_ns), t_ns)
        self._emit_json(self.ch_events, {"t_s": t_s, "kind": kind, "data": data}, t_ns)
        text = {"start": f"run start: {self.scenario.name}, N={self.n}, seed {self.seed}",
                "travel_start": f"travel starts at {t_s:.1f} s (biconnected: {data.get('biconnected')})",
                "arrived": f"robot {data.get('robot')} arrived after {data.get('travel_time_s', 0):.1f} s",
                "start_order": f"robots {data.get('robots')} order travel to start at "
                               f"{data.get('start_at_s', 0):.1f} s",
                "all_started": f"every robot travels (start skew {data.get('skew_s', 0):.1f} s)",
                "end": f"run end at {t_s:.1f} s"}.get(kind, f"{kind}: {data}")
        self._log_line(t_s, LogLevel.Info, text)

    def on_table_changes(self, t_s: float, changes: TableChanges) -> None:
        if changes.expired.shape[0]:
            self._expired_keys = changes.expired
            self._expired_at = changes.expired_at_s

    def on_step(self, snap: StepSnapshot) -> None:
        t_s = snap.t_s
        t_ns = to_ns(t_s)
        n = self.n
        self._emit(self.ch_packets, self._packets.encode(t_s), t_ns)
        view = snap.table
        keys = view.keys(n)
        age = t_s - view.heard_at_s
        self._emit(self.ch_tables, self._table_batch(t_s, keys, view.seq, view.heard_at_s, age), t_ns)

        r = self._rows
        pos, bel, vel = snap.true_position, snap.believed_position, snap.velocity
        for k, c in enumerate(("x", "y", "z")):
            r[f"{c}_m"] = pos[:, k]
            r[f"believed_{c}_m"] = bel[:, k]
            r[f"v{c}_mps"] = vel[:, k]
            r[f"fg_{c}"] = snap.f_guidance[:, k]
            r[f"ft_{c}"] = snap.f_topology[:, k]
            r[f"frs_{c}"] = snap.f_resultant[:, k]
        r["speed_mps"] = np.sqrt(np.einsum("ij,ij->i", vel, vel))
        r["alpha_ratio"] = snap.alpha_ratio
        r["beta_ratio"] = snap.beta_ratio
        r["next_waypoint"] = snap.next_waypoint
        r["role"] = snap.role
        r["hop_index"] = snap.hop_index
        r["arrived"] = snap.arrived
        r["alive"] = snap.alive
        if snap.odometer_m is not None:
            r["odometer_m"] = snap.odometer_m
        size = np.bincount(view.owner, minlength=n)
        r["table_size"] = size
        sums = np.bincount(view.owner, weights=age, minlength=n)
        r["table_age_mean_s"] = np.where(size > 0, sums / np.maximum(size, 1), 0.0)
        amax = np.zeros(n)
        np.maximum.at(amax, view.owner, age)
        r["table_age_max_s"] = amax
        head = (enc_double(ROBOT_STATES_T, t_s) + enc_bool(ROBOT_STATES_TRAVELLING, snap.travelling)
                + enc_bool(ROBOT_STATES_CONNECTED, snap.connected))
        self._emit(self.ch_state, head + r.tobytes(), t_ns)

        self._emit_json(self.ch_summary, self._summary(snap, age, r["speed_mps"]), t_ns)
        if t_s + 1e-9 >= self._next_scene_s:
            self._next_scene_s += self.scene_period_s
            self._scene_update(snap, t_ns)
        self._pace(t_s)

    def _table_batch(self, t_s: float, keys: IntArray, seq: IntArray, heard: FloatArray,
                     age: FloatArray) -> bytes:
        n = self.n
        prev, pseq = self._prev_keys, self._prev_seq
        at = np.searchsorted(prev, keys)
        found = at < prev.shape[0]
        found[found] = prev[at[found]] == keys[found]
        refreshed = found.copy()
        refreshed[found] = pseq[at[found]] != seq[found]
        still = np.zeros(prev.shape[0], dtype=bool)
        still[at[found]] = True
        removed = prev[~still]
        expired_at = np.full(removed.shape[0], np.nan)
        if self._expired_keys.shape[0] and removed.shape[0]:
            order = np.argsort(self._expired_keys)
            ek, ea = self._expired_keys[order], self._expired_at[order]
            j = np.minimum(np.searchsorted(ek, removed), ek.shape[0] - 1)
            hit = ek[j] == removed
            expired_at[hit] = ea[j[hit]]
        self._expired_keys = np.zeros(0, dtype=np.int64)
        self._prev_keys, self._prev_seq = keys, seq
        added = ~found
        cols: dict[str, NDArray[Any]] = {
            "added_owner": keys[added] // n, "added_neighbour": keys[added] % n,
            "added_heard_t_s": heard[added], "added_seq": seq[added],
            "refreshed_owner": keys[refreshed] // n, "refreshed_neighbour": keys[refreshed] % n,
            "refreshed_heard_t_s": heard[refreshed], "refreshed_seq": seq[refreshed],
            "removed_owner": removed // n, "removed_neighbour": removed % n,
            "removed_expired_t_s": expired_at,
        }
        out = [enc_double(TABLE_T, t_s)]
        for name, values in cols.items():
            number, dtype = TABLE_COLUMNS[name]
            out.append(enc_packed(number, values.astype(dtype)))
        out.append(enc_varint_field(TABLE_ENTRIES, keys.shape[0]))
        out.append(enc_double(TABLE_AGE_MEAN, float(age.mean()) if age.shape[0] else 0.0))
        out.append(enc_double(TABLE_AGE_MAX, float(age.max()) if age.shape[0] else 0.0))
        return b"".join(out)

    def _summary(self, snap: StepSnapshot, age: FloatArray, speed: FloatArray) -> dict[str, Any]:
        # The delivery ratio is cumulative over every packet logged so far, as the run's metric is.
        alive = snap.alive
        n_alive = int(alive.sum())
        pk = self._packets
        in_range = pk.delivered_total + pk.lost_in_range_total
        wp = snap.next_waypoint
        k = max(1, self._waypoints.shape[0] - 1)
        # Progress of a robot: the fraction of the path's legs behind it (1 once it has arrived).
        progress = np.where(snap.arrived, 1.0, np.clip((wp - 1) / k, 0.0, 1.0))
        summary: dict[str, Any] = {
            "t_s": snap.t_s, "travelling": snap.travelling, "connected": int(snap.connected),
            "alive": n_alive, "arrived": int((snap.arrived & alive).sum()),
            "arrived_fraction": float((snap.arrived & alive).sum() / max(1, n_alive)),
            "travel_progress": float(progress[alive].mean()) if n_alive else 0.0,
            "true_links": int(snap.true_src.shape[0] // 2), "believed_links": snap.table.size,
            "mean_speed_mps": float(speed[alive].mean()) if n_alive else 0.0,
            "max_speed_mps": float(speed[alive].max()) if n_alive else 0.0,
        }
        # Receptions lost so far, one count per reason (loss_reason codes), for the layout's plot.
        summary.update({f"lost_{reason}": k
                        for reason, k in zip(LOSS_REASONS, pk.lost_by_reason, strict=True)})
        # Undefined before anything was in range / while every table is empty: the field is absent (a gap
        # in a plot). Not null: Lichtblick refuses a channel whose JSON schema allows ["number", "null"].
        if in_range:
            summary["delivery_ratio"] = pk.delivered_total / in_range
        if age.shape[0]:
            summary["table_age_mean_s"] = float(age.mean())
            summary["table_age_max_s"] = float(age.max())
        return summary

    def _scene_update(self, snap: StepSnapshot, t_ns: int) -> None:
        sc = self._scene
        pos = snap.true_position
        alive = snap.alive
        centre = pos[alive].mean(axis=0) if alive.any() else pos.mean(axis=0)
        cx, cy, cz = centre.tolist()
        sec, nsec = divmod(t_ns, 1_000_000_000)
        self.ch_tf.log(FrameTransform(timestamp=Timestamp(sec=sec, nsec=nsec), parent_frame_id="world",
                                      child_frame_id="swarm", translation=Vector3(x=cx, y=cy, z=cz),
                                      rotation=Quaternion(x=0, y=0, z=0, w=1)), log_time=t_ns)
        self.messages += 1
        if snap.t_s + 1e-9 >= self._next_static_s:
            # The static scene is resent now and then (not every update) for late-joining live viewers.
            self._next_static_s += STATIC_RESEND_S
            self._emit(self.ch_scene["static"], sc.static(t_ns), t_ns)
            if self._log_history_last is not None:  # so is the log up to now (no viewer keeps it)
                self._emit(self.ch_log_history, self._log_history_last, t_ns)
        self._emit(self.ch_scene["robots"], sc.robots(t_ns, pos, snap.role, alive), t_ns)
        self._emit(self.ch_scene["labels"], sc.labels(t_ns, pos, snap.hop_index), t_ns)
        self._emit(self.ch_scene["forces"],
                   sc.forces(t_ns, pos, snap.f_guidance, snap.f_topology, snap.f_resultant, alive), t_ns)
        view = snap.table
        self._emit(self.ch_scene["believed"], sc.believed_links(t_ns, pos, view.owner, view.neighbour), t_ns)
        self._emit(self.ch_scene["true"], sc.true_links(t_ns, pos, snap.true_src, snap.true_dst), t_ns)

    def _pace(self, t_s: float) -> None:
        if self.live is None or self.live.speed <= 0:
            return
        ahead = t_s / self.live.speed - (time.perf_counter() - self._wall0)
        if ahead > 0:
            time.sleep(ahead)

    # -------------------------------------------------------------------------------- closing
    def identification(self) -> dict[str, str]:
        """What identifies the run, known before it starts: the ``netswarm.start`` record's contents.

        Written first, right after the file header, so that a file cut short by a crash (and
        recovered) still says which scenario, seed and version it records and where its time starts.
        No wall-clock time: equal runs give equal bytes.
        """
        sc = self.scenario
        ident = {
            "schema_version": SCHEMA_VERSION,
            "scenario_name": sc.name,
            "scenario_toml": scenario_toml(sc),
            "scenario_json": json.dumps(sc.model_dump(mode="json"), sort_keys=True),
            "seed": str(self.seed),
            "version": __version__,
            "command": json.dumps(self.command),
            "epoch_ns": str(EPOCH_NS),
            "start_ns": str(EPOCH_NS),  # log time of the run's start, t = 0 s
            "time_unit": "log_time = epoch_ns + round(t_s * 1e9)",
            "scene_rate_hz": repr(self.scene_rate_hz),
            "loss_reasons": json.dumps(list(LOSS_REASONS)),
        }
        plugins = installed_plugins()
        if plugins:  # which plug-in versions the scenario's kinds may come from (none: the key is absent)
            ident["plugins"] = json.dumps(plugins)
        return ident

    def metadata(self, complete: bool, reason: str) -> dict[str, str]:
        """The closing ``netswarm`` record: the identification, how the run ended, and its metrics."""
        meta = self.identification()
        del meta["start_ns"]  # the closing record keeps exactly the keys it always had
        meta.update({
            "complete": "true" if complete else "false",
            "end_reason": reason,
            "pair_radius_m": repr(self.pair_radius_m),
            "metrics_json": json.dumps(json_safe(self.end_metrics)) if self.end_metrics else "",
        })
        return meta

    def close(self, *, complete: bool, reason: str = "finished") -> Path | None:
        """Finish the file (valid either way) and move it to its final name; returns that name."""
        if self._closed:
            return self.final_path
        self._closed = True
        try:
            # Ctrl-C or SIGTERM while the file is being finished waits until it is: the file ends up
            # whole under its final name, then the signal acts as it would have.
            with _signals_deferred():
                return self._finish(complete, reason)
        finally:
            self._unquiet()

    def _finish(self, complete: bool, reason: str) -> Path | None:
        self._stop_live()
        if self._writer is None or self._tmp is None or self.target is None:
            return None
        failed: BaseException | None = None
        try:
            self._writer.write_metadata(CLOSE_RECORD, self.metadata(complete, reason))
            self._writer.close()
            assert self._file is not None
            self._file.fh.close()
        except (OSError, RuntimeError) as err:
            failed = err
        if failed is not None or (self._file is not None and self._file.error is not None):
            self._tmp.unlink(missing_ok=True)
            cause = self._file.error if self._file is not None and self._file.error else failed
            detail = getattr(cause, "strerror", None) or str(cause)
            raise RecordingError(f"--mcap: write failed ({detail})", bad_input=False)
        final = self.target if complete else incomplete_path(self.target)
        os.replace(self._tmp, final)
        self.final_path = final
        return final

    def abandon(self) -> None:
        """Drop the temporary file without finishing it (the write itself failed)."""
        self._closed = True
        self._stop_live()
        if self._writer is not None:
            with contextlib.suppress(OSError, RuntimeError):
                self._writer.close()
        if self._file is not None:
            with contextlib.suppress(OSError):
                self._file.fh.close()
        if self._tmp is not None:
            self._tmp.unlink(missing_ok=True)
        self._unquiet()

    def _unquiet(self) -> None:
        if self._quiet is not None:
            logging.getLogger(_SDK_LOGGER).removeFilter(self._quiet)
            self._quiet = None

    def _stop_live(self) -> None:
        if self._bridge is not None:
            self._bridge.stop()
            self._bridge = None
        if self._server is not None:
            self._server.stop()
            self._server = None

    def __enter__(self) -> McapRecorder:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc_type is None:
            self.close(complete=True)
        elif isinstance(exc, RecordingError):
            self.abandon()
        else:
            reason = "interrupted" if isinstance(exc, KeyboardInterrupt) else f"error: {exc_type.__name__}"
            # The original exception is the one to report, not a failure to finish the file.
            with contextlib.suppress(RecordingError):
                self.close(complete=False, reason=reason)


@contextlib.contextmanager
def _signals_deferred() -> Iterator[None]:
    """Hold SIGINT and SIGTERM (main thread only) for the block; deliver them, in order, after it."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    pending: list[int] = []
    saved: dict[int, Any] = {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        handler = signal.getsignal(sig)
        if handler is not None:  # None: a handler not installed from Python, left alone
            saved[sig] = handler
            signal.signal(sig, lambda signum, frame: pending.append(signum))
    try:
        yield
    finally:
        for held, handler in saved.items():
            signal.signal(held, handler)
        for signum in pending:
            signal.raise_signal(signum)


# foxglove-sdk reports a failed write of a message through Python logging (this logger, WARNING, with the
# Python traceback embedded) before the recorder stops the run with its own one-line error. The filter
# drops exactly those records, and only once its recorder's file has failed; every other record passes.
_SDK_LOGGER = "foxglove.log_sink_set"


class _SdkWriteFailureFilter(logging.Filter):
    def __init__(self, file: GuardedFile) -> None:
        super().__init__()
        self.file = file

    def filter(self, record: logging.LogRecord) -> bool:
        return self.file.error is None or "McapError(Io(" not in record.getMessage()


_SUMMARY_SCHEMA: dict[str, Any] = {
    "title": "netswarm.SwarmSummary", "type": "object",
    "properties": {k: {"type": "number"} for k in (
        "t_s", "connected", "alive", "arrived", "arrived_fraction", "travel_progress", "true_links",
        "believed_links", "delivery_ratio", "table_age_mean_s", "table_age_max_s", "mean_speed_mps",
        "max_speed_mps", *(f"lost_{reason}" for reason in LOSS_REASONS))}
    | {"travelling": {"type": "boolean"}},
}
_LOG_HISTORY_SCHEMA: dict[str, Any] = {
    "title": "netswarm.LogHistory", "type": "object",
    "properties": {"t_s": {"type": "number"}, "lines": {"type": "integer"},
                   "entries": {"type": "array", "items": {"type": "object", "properties": {
                       "n": {"type": "integer"}, "t_s": {"type": "number"}, "text": {"type": "string"}}}}},
}
_EVENT_SCHEMA: dict[str, Any] = {
    "title": "netswarm.RunEvent", "type": "object",
    "properties": {"t_s": {"type": "number"}, "kind": {"type": "string"}, "data": {"type": "object"}},
}
