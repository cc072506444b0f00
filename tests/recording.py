"""Shared helpers for the recording tests: small scenarios and a decoder for every channel of a log."""

from __future__ import annotations

import errno
import json
import math
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory

from netswarm.config import Scenario, parse_scenario


def small_scenario(**tables: dict[str, Any]) -> Scenario:
    """Five robots, a 1.5 km line, a lossy channel with random latency: every event kind occurs."""
    data: dict[str, Any] = {
        "name": "rec_small", "seed": 3, "swarm": {"n_robots": 5},
        "path": {"kind": "line", "length_m": 1500.0},
        "radio": {"loss": [{"kind": "bernoulli", "p": 0.15}],
                  "latency": {"kind": "uniform", "low_s": 0.01, "high_s": 0.08}},
    }
    for table, values in tables.items():
        data.setdefault(table, {}).update(values)
    return parse_scenario(data)


def decoded_messages(path: Path) -> Iterator[tuple[str, str, int, Any]]:
    """(topic, schema name, log time, decoded message) for every message, decoded by its own schema."""
    factory = DecoderFactory()
    with path.open("rb") as fh:
        reader = make_reader(fh)
        for schema, channel, message in reader.iter_messages(log_time_order=False):
            assert schema is not None, channel.topic
            if channel.message_encoding == "json":
                assert schema.encoding == "jsonschema"
                decoded: Any = json.loads(message.data)
            else:
                decoder = factory.decoder_for(channel.message_encoding, schema)
                assert decoder is not None, channel.topic
                decoded = decoder(message.data)
            yield channel.topic, schema.name, message.log_time, decoded


class FullDisk:
    """A file whose writes fail with ENOSPC once ``limit`` bytes are written (for the full-disk tests)."""

    def __init__(self, fh: Any, limit: int) -> None:
        self.fh, self.limit, self.n = fh, limit, 0

    def write(self, data: bytes) -> int:
        self.n += len(data)
        if self.n > self.limit:
            raise OSError(errno.ENOSPC, "No space left on device")
        return int(self.fh.write(data))

    def seek(self, offset: int, whence: int = 0) -> int:
        return int(self.fh.seek(offset, whence))

    def flush(self) -> None:
        self.fh.flush()

    def close(self) -> None:
        self.fh.close()


def metrics_equal(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Field-by-field equality where NaN equals NaN."""
    if a.keys() != b.keys():
        return False
    for k, va in a.items():
        vb = b[k]
        if isinstance(va, float) and isinstance(vb, float) and math.isnan(va) and math.isnan(vb):
            continue
        if va != vb:
            return False
    return True
