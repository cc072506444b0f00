"""A cohesion metric: how far the swarm spreads from its centroid while it travels.

At each control step of travel, the swarm radius is the largest true distance of a live robot from the
live robots' centroid. ``swarm_radius_mean_m`` and ``swarm_radius_max_m`` summarise it over the steps;
both are absent (None) for a run whose travel never started. A controller that keeps the paper's lattice
(Rd apart) keeps the radius near what N robots at Rd need; one that strings out or splits shows it here.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Literal

import numpy as np

from netswarm.metrics.extra import MetricContext
from netswarm.plugins import Plugin
from netswarm.record.recorder import StepSnapshot
from netswarm.schema import PluginConfig


class SwarmRadius(PluginConfig):
    """``run.metrics`` entry: ``{ kind = "swarm_radius" }``."""

    kind: Literal["swarm_radius"] = "swarm_radius"


class SwarmRadiusMetric:
    def __init__(self, cfg: SwarmRadius, ctx: MetricContext) -> None:
        self._sum = 0.0
        self._n = 0
        self._max = -math.inf

    def observe(self, snapshot: StepSnapshot) -> None:
        if not snapshot.travelling or not snapshot.alive.any():
            return
        pos = snapshot.true_position[snapshot.alive]  # ground truth: metrics are judged on it
        radius = float(np.linalg.norm(pos - pos.mean(axis=0), axis=1).max())
        self._sum += radius
        self._n += 1
        self._max = max(self._max, radius)

    def finish(self) -> Mapping[str, float | None]:
        if self._n == 0:
            return {"swarm_radius_mean_m": None, "swarm_radius_max_m": None}
        return {"swarm_radius_mean_m": self._sum / self._n, "swarm_radius_max_m": self._max}


PLUGIN = Plugin(SwarmRadius, SwarmRadiusMetric)
