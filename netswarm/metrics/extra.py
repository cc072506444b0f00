"""Extra metrics: what a ``run.metrics`` entry builds, and what it is given (netswarm.plugins).

The paper's metrics and netswarm's network metrics are built in (:mod:`netswarm.metrics`). An extra
metric — built in, such as ``polarisation`` (:mod:`netswarm.metrics.flocking`), or a plug-in's — is a
:class:`MetricConsumer` built by ``build(config, MetricContext)``: the run feeds it every control step's
:class:`~netswarm.record.recorder.StepSnapshot` and collects its values by name at the end, into
``RunResult.extra_metrics``, the run's JSON, the store and the exports.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol

from netswarm.config import Scenario
from netswarm.geometry.paths import Path
from netswarm.record.recorder import StepSnapshot

__all__ = ["MetricConsumer", "MetricContext"]


@dataclass(frozen=True)
class MetricContext:
    """What a metric's ``build(config, ctx)`` gets: the scenario and the path, to judge by."""

    scenario: Scenario
    path: Path


class MetricConsumer(Protocol):
    """Fed every control step's snapshot (ground truth and belief, ``travelling`` telling whether the
    travel clock runs), it returns its values by name at the end. A value the run leaves undefined is
    None (NaN is read as None), never a made-up number."""

    def observe(self, snapshot: StepSnapshot) -> None: ...

    def finish(self) -> Mapping[str, float | int | bool | None]: ...
