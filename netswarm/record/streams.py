"""The streams behind the MCAP recorder: packet-event batches, the run log's history, the guarded output
file, TOML and JSON.

:class:`PacketLog` is the medium's observer: it buffers one control step's HELLOs, deliveries and losses
with a few list appends per broadcast and encodes them as one ``netswarm.PacketBatch`` (packed columns,
each event with its own time) when the step is logged, so nothing accumulates beyond a step.

:class:`LogHistory` makes the run log readable after a seek. A viewer's log panel shows the ``/log``
lines it has played through, so after a jump it holds only the latest; ``/log/history`` carries, with
every new line, the log up to that line (the newest ``keep`` lines, newest first) in one message, and a
viewer shows the latest message of a topic at any playhead.
"""

from __future__ import annotations

import json
import math
from collections import deque
from itertools import chain
from typing import Any, BinaryIO

import numpy as np
from numpy.typing import NDArray

from netswarm.config import Scenario
from netswarm.radio.medium import BatchLosses, LossReason, MediumObserver
from netswarm.radio.packets import HELLO_WIDTH, Hello
from netswarm.record.pbwire import enc_double, enc_packed
from netswarm.record.schemas import LOSS_REASONS, PACKET_COLUMNS, PACKET_T

__all__ = ["GuardedFile", "LogHistory", "PacketLog", "json_safe", "scenario_toml", "toml_value"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

_LOSS_CODE = {LossReason.OUT_OF_RANGE: 0, LossReason.CHANNEL: 1, LossReason.RECEIVER_FAILED: 2,
              LossReason.JAMMED: 3, LossReason.HALF_DUPLEX: 4, LossReason.COLLISION: 5,
              LossReason.BELOW_SINR: 6, LossReason.DEFERRED: 7}
assert tuple(sorted(_LOSS_CODE, key=_LOSS_CODE.__getitem__)) == LOSS_REASONS
_H = {name: i for i, name in enumerate(Hello._fields)}


# ------------------------------------------------------------------------------------ TOML
def toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string is a valid TOML basic string
    if isinstance(v, list | tuple):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {toml_value(x)}" for k, x in v.items() if x is not None) + " }"
    raise TypeError(f"cannot write {type(v).__name__} as TOML")


def scenario_toml(scenario: Scenario) -> str:
    """The scenario as a TOML document that ``load_scenario`` reads back to an equal scenario."""
    data = scenario.model_dump(mode="json")
    lines = [f"{k} = {toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    for table, body in data.items():
        if isinstance(body, dict):
            lines.append(f"\n[{table}]")
            lines += [f"{k} = {toml_value(v)}" for k, v in body.items() if v is not None]
    return "\n".join(lines) + "\n"


def json_safe(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None if math.isnan(value) else ("inf" if value > 0 else "-inf")
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if isinstance(value, np.generic):
        return json_safe(value.item())
    return value


# ------------------------------------------------------------------------------------ the run log
class LogHistory:
    """The run log up to now, as one JSON message per new line (``/log/history``).

    Each message is ``{"t_s", "lines", "entries": [{"n", "t_s", "text"}, ...]}``: ``lines`` counts every
    line so far, ``entries`` holds the newest ``keep`` of them, newest first (so a panel of fixed
    height shows the latest at the top). Entries are encoded once, so a message costs a join.
    """

    def __init__(self, keep: int = 200) -> None:
        self.keep = keep
        self.lines = 0
        self._entries: deque[str] = deque(maxlen=keep)

    def add(self, t_s: float, text: str) -> bytes:
        """Record one line; returns the message that shows the log up to and including it."""
        self.lines += 1
        self._entries.appendleft(json.dumps({"n": self.lines, "t_s": t_s, "text": text},
                                            separators=(",", ":")))
        head = json.dumps({"t_s": t_s, "lines": self.lines}, separators=(",", ":"))[:-1]
        return f'{head},"entries":[{",".join(self._entries)}]}}'.encode()


# ------------------------------------------------------------------------------------ the file
class GuardedFile:
    """The file object foxglove-sdk writes to; remembers the first write error (e.g. a full disk).

    foxglove-sdk reports a failed write only when the writer is closed, so the recorder checks
    :attr:`error` after every message and stops the run at once.
    """

    def __init__(self, fh: BinaryIO) -> None:
        self.fh = fh
        self.error: OSError | None = None

    def write(self, data: bytes | bytearray) -> int:
        try:
            n = self.fh.write(data)
        except OSError as err:
            self.error = self.error or err
            raise
        return n

    def seek(self, offset: int, whence: int = 0) -> int:
        return self.fh.seek(offset, whence)

    def flush(self) -> None:
        try:
            self.fh.flush()
        except OSError as err:
            self.error = self.error or err
            raise


class PacketLog(MediumObserver):
    """The medium's hooks: buffer one step's HELLOs, deliveries and losses (a few list appends each, or
    a batched medium's arrays as they come)."""

    batched = True

    def __init__(self) -> None:
        self.delivered_total = 0
        self.lost_by_reason = [0] * len(LOSS_REASONS)  # lost so far, by loss_reason code
        self.clear()

    @property
    def lost_in_range_total(self) -> int:
        """Receptions in range and lost so far: the delivery ratio's misses (every reason but out of
        range, and but deferred, a HELLO never sent)."""
        return sum(self.lost_by_reason) - self.lost_by_reason[_LOSS_CODE[LossReason.OUT_OF_RANGE]] \
            - self.lost_by_reason[_LOSS_CODE[LossReason.DEFERRED]]

    def clear(self) -> None:
        self.hello_t: list[float] = []
        self.hellos: list[Hello] = []
        self.delivered: list[int] = []
        self.recv: list[IntArray] = []
        self.dist: list[FloatArray] = []
        self.lat: list[FloatArray] = []
        self.loss_meta: list[tuple[float, int, int, int, int]] = []
        self.loss_recv: list[IntArray] = []
        self.row_t: list[FloatArray] = []  # a batched medium's HELLOs: send times, rows, receptions
        self.rows: list[FloatArray] = []
        self.row_counts: list[IntArray] = []

    def on_transmit(self, t_s: float, hello: Hello, receivers: IntArray, distance_m: FloatArray,
                    latency_s: FloatArray) -> None:
        self.hello_t.append(t_s)
        self.hellos.append(hello)
        self.delivered.append(receivers.shape[0])
        self._deliveries(receivers, distance_m, latency_s)

    def _deliveries(self, receivers: IntArray, distance_m: FloatArray, latency_s: FloatArray) -> None:
        n = int(receivers.shape[0])
        self.delivered_total += n
        if n:
            self.recv.append(receivers)
            self.dist.append(distance_m)
            self.lat.append(latency_s)

    def on_batch(self, t_s: FloatArray, rows: FloatArray, counts: IntArray, receivers: IntArray,
                 distance_m: FloatArray, latency_s: FloatArray, losses: BatchLosses) -> None:
        if not t_s.shape[0]:
            return
        self.row_t.append(t_s)
        self.rows.append(rows)
        self.row_counts.append(counts)
        self._deliveries(receivers, distance_m, latency_s)
        if losses.runs.shape[0]:
            first = np.concatenate(([0], np.cumsum(losses.runs)[:-1]))
            h = losses.hello[first]
            codes = [_LOSS_CODE[r] for r in losses.reason]
            self.loss_meta.extend(zip(t_s[h].tolist(), rows[h, _H["sender"]].astype(np.int64).tolist(),
                                      rows[h, _H["seq"]].astype(np.int64).tolist(), codes,
                                      losses.runs.tolist(), strict=True))
            for code, k in zip(codes, losses.runs.tolist(), strict=True):
                self.lost_by_reason[code] += k
            self.loss_recv.append(losses.receivers)

    def on_deferred(self, t_s: FloatArray, rows: FloatArray) -> None:
        code = _LOSS_CODE[LossReason.DEFERRED]
        self.loss_meta.extend((t, int(s), int(q), code, 1) for t, s, q in zip(
            t_s.tolist(), rows[:, _H["sender"]].tolist(), rows[:, _H["seq"]].tolist(), strict=True))
        self.loss_recv.append(np.full(t_s.shape[0], -1, dtype=np.int64))
        self.lost_by_reason[code] += int(t_s.shape[0])

    def on_loss(self, t_s: float, hello: Hello, receivers: IntArray, reason: str) -> None:
        code = _LOSS_CODE[reason]
        self.loss_meta.append((t_s, hello.sender, hello.seq, code, receivers.shape[0]))
        self.lost_by_reason[code] += receivers.shape[0]
        self.loss_recv.append(receivers)

    def encode(self, t_s: float) -> bytes:
        m = len(self.hellos)
        cols: dict[str, NDArray[Any]] = {}
        assert not (m and self.rows), "one medium path per run"
        if self.rows:
            h = np.concatenate(self.rows)
            m = h.shape[0]
            t = np.concatenate(self.row_t)
            counts = np.concatenate(self.row_counts).astype(np.int64)
        elif m:
            h = np.fromiter(chain.from_iterable(self.hellos), dtype=np.float64,
                            count=m * HELLO_WIDTH).reshape(m, HELLO_WIDTH)
            t = np.array(self.hello_t)
            counts = np.array(self.delivered, dtype=np.int64)
        if m:
            cols.update(hello_t_s=t, hello_sender=h[:, _H["sender"]], hello_seq=h[:, _H["seq"]],
                        hello_sent_at_s=h[:, _H["sent_at_s"]], hello_x_m=h[:, _H["x_m"]],
                        hello_y_m=h[:, _H["y_m"]], hello_z_m=h[:, _H["z_m"]],
                        hello_role=h[:, _H["role"]], hello_hop_index=h[:, _H["hop_index"]],
                        hello_arrived=h[:, _H["arrived"]], hello_delivered=counts)
            if "leader_seq" in _H:
                cols["hello_leader_seq"] = h[:, _H["leader_seq"]]
            if self.recv:
                cols.update(delivery_receiver=np.concatenate(self.recv),
                            delivery_sender=np.repeat(h[:, _H["sender"]], counts),
                            delivery_seq=np.repeat(h[:, _H["seq"]], counts),
                            delivery_sent_t_s=np.repeat(t, counts),
                            delivery_latency_s=np.concatenate(self.lat),
                            delivery_distance_m=np.concatenate(self.dist))
        if self.loss_meta:
            meta = np.array(self.loss_meta, dtype=np.float64)
            k = meta[:, 4].astype(np.int64)
            cols.update(loss_t_s=np.repeat(meta[:, 0], k), loss_receiver=np.concatenate(self.loss_recv),
                        loss_sender=np.repeat(meta[:, 1], k), loss_seq=np.repeat(meta[:, 2], k),
                        loss_reason=np.repeat(meta[:, 3], k))
        self.clear()
        out = [enc_double(PACKET_T, t_s)]
        for name, values in cols.items():
            number, dtype = PACKET_COLUMNS[name]
            out.append(enc_packed(number, values.astype(dtype)))
        return b"".join(out)
