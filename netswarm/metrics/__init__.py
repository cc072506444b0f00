"""Metrics, judged on ground truth: the paper's (§IV-A) and the network's (:mod:`~netswarm.metrics.core`),
the leader case's hop indices (:mod:`~netswarm.metrics.hierarchy`), Table IV's obstacle metrics
(:mod:`~netswarm.metrics.obstacles`), the one wiring the run and the log reader both feed
(:mod:`~netswarm.metrics.observer`), and extra metrics named in a scenario (:mod:`~netswarm.metrics.extra`;
built in: :mod:`~netswarm.metrics.flocking`). The core names are re-exported here."""

from __future__ import annotations

from netswarm.metrics.core import (
    MetricsAccumulator,
    RunMetrics,
    component_minima,
    components,
    fold_run,
    jain_index,
    true_arrivals,
)

__all__ = ["MetricsAccumulator", "RunMetrics", "component_minima", "components", "fold_run", "jain_index",
           "true_arrivals"]
