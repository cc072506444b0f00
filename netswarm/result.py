"""What a run returns: :class:`RunResult`, and :func:`describe`, its JSON-ready record.

The metrics (:class:`~netswarm.metrics.RunMetrics`, judged on ground truth), the channel's counters, the
final true positions and declared arrival times, the protocol events in order, the values of the
scenario's extra metrics, and what identifies the run: scenario, seed, version and the code fingerprint
(:mod:`netswarm.fingerprint`), so that results of different code are never mixed.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np

from netswarm.config import Scenario
from netswarm.fingerprint import code_fingerprint
from netswarm.metrics import RunMetrics
from netswarm.radio.counters import ChannelCounters
from netswarm.version import __version__

__all__ = ["RESERVED_NAMES", "RunResult", "describe"]

# Names an extra metric may not take: the built-in metrics' and the result record's own.
RESERVED_NAMES = frozenset({f.name for f in fields(RunMetrics)}
                           | {"wall_time_s", "events", "version", "code"})


@dataclass(frozen=True)
class RunResult:
    scenario: Scenario
    seed: int
    metrics: RunMetrics
    counters: ChannelCounters
    wall_time_s: float
    events_processed: int
    final_positions: np.ndarray = field(repr=False)
    arrival_times_s: np.ndarray = field(repr=False)
    version: str = __version__
    # Which simulator code made it (netswarm.fingerprint): results of other code are not mixed in.
    code: str = field(default_factory=code_fingerprint)
    # Protocol events (travel start, claims, releases, walks, failures): (t_s, kind, data), in order.
    events: tuple[tuple[float, str, dict[str, Any]], ...] = field(default=(), repr=False)
    # Values of the scenario's extra metrics (run.metrics), by name; None where undefined.
    extra_metrics: dict[str, float | int | bool | None] = field(default_factory=dict)


def describe(result: RunResult) -> dict[str, Any]:
    """A JSON-ready record of a run: its metrics plus what identifies it."""
    return {
        "scenario": result.scenario.name,
        "seed": result.seed,
        "version": result.version,
        "code": result.code,
        "wall_time_s": result.wall_time_s,
        "events_processed": result.events_processed,
        "metrics": {**result.metrics.as_dict(), **result.extra_metrics},
        "events": [{"t_s": t, "kind": k, **d} for t, k, d in result.events],
    }
