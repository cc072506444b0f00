"""Flocking metrics from the literature beside the paper's: the swarm's polarisation.

The paper judges a swarm by travel time, distance, efficiency, the variance index and topology stability
(§IV-A). Comparing its controller with flocking controllers (Olfati-Saber 2006, Vásárhelyi et al. 2018)
calls for the measure those papers use: the *order parameter* or polarisation (Vicsek et al. 1995),

    phi(t) = || sum_i v_i(t) || / sum_i || v_i(t) ||,

1 when every moving robot heads the same way, near 0 when headings cancel. It is an extra metric
(``run.metrics = [{ kind = "polarisation" }]``), registered in the ``netswarm.metric`` group exactly as a
plug-in's metric is, and judged on ground truth: the true velocities of the live robots that move
(speed above ``min_speed_mps``), over the control steps of travel.

Values: ``polarisation_mean`` (mean of phi over those steps) and ``polarisation_min``; both absent (None)
when no step had a moving robot.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Literal

import numpy as np

from netswarm.metrics.extra import MetricContext
from netswarm.plugins import METRICS, Plugin
from netswarm.record.recorder import StepSnapshot
from netswarm.schema import NonNegativeFloat, PluginConfig

__all__ = ["Polarisation", "PolarisationMetric", "polarisation"]


class Polarisation(PluginConfig):
    """``run.metrics`` entry: the order parameter over travel (robots slower than ``min_speed_mps`` are
    standing, and have no heading)."""

    kind: Literal["polarisation"] = "polarisation"
    min_speed_mps: NonNegativeFloat = 0.1


def polarisation(velocity: np.ndarray, min_speed_mps: float = 0.0) -> float:
    """phi = |sum v| / sum |v| over the rows faster than ``min_speed_mps``; NaN when there are none."""
    speed = np.linalg.norm(velocity, axis=1)
    moving = speed > min_speed_mps
    total = float(speed[moving].sum())
    if total == 0.0:
        return math.nan
    return float(np.linalg.norm(velocity[moving].sum(axis=0)) / total)


class PolarisationMetric:
    def __init__(self, cfg: Polarisation, ctx: MetricContext) -> None:
        self.min_speed_mps = cfg.min_speed_mps
        self._sum = 0.0
        self._n = 0
        self._min = math.inf

    def observe(self, snapshot: StepSnapshot) -> None:
        if not snapshot.travelling:
            return
        phi = polarisation(snapshot.velocity[snapshot.alive], self.min_speed_mps)
        if math.isnan(phi):
            return
        self._sum += phi
        self._n += 1
        self._min = min(self._min, phi)

    def finish(self) -> Mapping[str, float | None]:
        if self._n == 0:
            return {"polarisation_mean": None, "polarisation_min": None}
        return {"polarisation_mean": self._sum / self._n, "polarisation_min": self._min}


METRICS.register(Plugin(Polarisation, PolarisationMetric), origin="netswarm")
