"""Latency models, separate from loss (ns-3 keeps propagation delay apart from propagation loss).

A model returns one delay per surviving reception. ``constant`` returns a scalar so the medium can deliver
a whole broadcast in a single scheduled event; the random models return an array, and each reception is
then its own event at its own time.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from netswarm.config import ConstantLatency, ExponentialLatency, LatencyConfig, UniformLatency
from netswarm.plugins import LATENCY_MODELS, Plugin

__all__ = ["ConstantDelay", "DelayModel", "ExponentialDelay", "LatencyContext", "UniformDelay",
           "build_delay_model"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class LatencyContext:
    """What a latency model's ``build(config, ctx)`` gets (netswarm.plugins): its own random stream
    (``radio.latency``)."""

    rng: np.random.Generator


class DelayModel(Protocol):
    constant: bool

    def delays(self, n: int) -> FloatArray | float:
        ...


class ConstantDelay:
    constant = True

    def __init__(self, delay_s: float) -> None:
        self.delay_s = float(delay_s)

    def delays(self, n: int) -> float:
        return self.delay_s


class UniformDelay:
    constant = False

    def __init__(self, low_s: float, high_s: float, rng: np.random.Generator) -> None:
        self.low_s, self.high_s, self._rng = low_s, high_s, rng

    def delays(self, n: int) -> FloatArray:
        return self._rng.uniform(self.low_s, self.high_s, n)


class ExponentialDelay:
    constant = False

    def __init__(self, base_s: float, mean_s: float, rng: np.random.Generator) -> None:
        self.base_s, self.mean_s, self._rng = base_s, mean_s, rng

    def delays(self, n: int) -> FloatArray:
        return self.base_s + self._rng.exponential(self.mean_s, n)


def build_delay_model(cfg: LatencyConfig, rng: np.random.Generator) -> DelayModel:
    """The delay model of ``cfg`` through the latency registry (built-ins and plug-ins alike)."""
    plugin = LATENCY_MODELS.plugin_of(cfg, "radio.latency")
    model: DelayModel = plugin.build(cfg, LatencyContext(rng))
    return model


# The built-in models, registered as a plug-in's would be (netswarm.plugins).
LATENCY_MODELS.register(Plugin(ConstantLatency, lambda cfg, ctx: ConstantDelay(cfg.delay_s)),
                        origin="netswarm")
LATENCY_MODELS.register(Plugin(UniformLatency, lambda cfg, ctx: UniformDelay(cfg.low_s, cfg.high_s, ctx.rng)),
                        origin="netswarm")
LATENCY_MODELS.register(Plugin(ExponentialLatency, lambda cfg, ctx: ExponentialDelay(
    cfg.base_s, cfg.mean_s, ctx.rng)), origin="netswarm")
