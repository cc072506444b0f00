"""Loss models: small, single-purpose, chained (after ns-3's propagation-loss chain).

Each model answers one question for one broadcast: of these in-range receivers, at these distances,
which receptions does *this* mechanism destroy? A chain keeps a reception only if every model keeps it,
so ``[Bernoulli(0.1), Distance(...)]`` composes independent mechanisms. Models never see positions or
other robots — the medium hands them the already range-limited candidates.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from netswarm.config import BernoulliLoss, DistanceLoss, GilbertElliottLoss, LossConfig, NoLoss
from netswarm.plugins import LOSS_MODELS, Plugin

__all__ = [
    "BernoulliLossModel",
    "DistanceLossModel",
    "GilbertElliottLossModel",
    "LossChain",
    "LossContext",
    "LossModel",
    "UniformStream",
    "WindowedLossModel",
    "build_loss_chain",
]

IntArray = NDArray[np.int64]
FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


class UniformStream:
    """Uniform [0, 1) draws from ``rng``, generated in blocks and handed out in order.

    ``take(3); take(2)`` returns exactly what ``rng.random(5)`` would (each double consumes one 64-bit
    output of the bit generator), so buffering changes no result — it only replaces one generator call
    per broadcast with one per few thousand receptions.
    """

    def __init__(self, rng: np.random.Generator, block: int = 4096) -> None:
        self._rng = rng
        self._block = block
        self._buf = np.zeros(0)
        self._i = 0

    def take(self, k: int) -> FloatArray:
        i = self._i
        if i + k > self._buf.shape[0]:
            self._buf = np.concatenate((self._buf[i:], self._rng.random(max(self._block, k))))
            i = 0
        self._i = i + k
        return self._buf[i : i + k]


@dataclass(frozen=True)
class LossContext:
    """What a loss model's ``build(config, ctx)`` gets besides its config (netswarm.plugins): the swarm's
    size, the radio range Rc, the model's own random stream (``radio.loss.<index>``: switching another
    model on leaves its draws unchanged) and the simulated clock (seconds), for models that change in
    time."""

    n_robots: int
    range_m: float
    rng: np.random.Generator
    clock: Callable[[], float]


class LossModel(Protocol):
    """What a loss model is, built-in or a plug-in's (``netswarm.loss``; built by its registered
    ``build(config, LossContext)``). ``keep`` draws from the model's own stream for every candidate."""

    name: str
    uses_distance: bool  # False lets the medium skip computing distances for this chain

    def keep(self, sender: int, receivers: IntArray, distance_m: FloatArray) -> BoolArray:
        """True where the reception survives this model."""
        ...


class BernoulliLossModel:
    """Independent loss with a fixed probability per reception."""

    name = "bernoulli"
    uses_distance = False

    def __init__(self, p: float, rng: np.random.Generator) -> None:
        self.p = p
        self._u = UniformStream(rng)

    def keep(self, sender: int, receivers: IntArray, distance_m: FloatArray) -> BoolArray:
        return self._u.take(receivers.shape[0]) >= self.p

    def keep_many(self, senders: IntArray, receivers: IntArray, distance_m: FloatArray,
                  counts: IntArray) -> BoolArray:
        # One draw per reception, whoever sent it: many broadcasts draw as one.
        return self.keep(-1, receivers, distance_m)


class DistanceLossModel:
    """Reception probability falling toward the range limit: p_loss = loss_at_range * (d/Rc)^exponent."""

    name = "distance"
    uses_distance = True

    def __init__(self, exponent: float, loss_at_range: float, range_m: float,
                 rng: np.random.Generator) -> None:
        self.exponent = exponent
        self.loss_at_range = loss_at_range
        self.range_m = range_m
        self._u = UniformStream(rng)

    def loss_probability(self, distance_m: FloatArray) -> FloatArray:
        ratio = np.clip(distance_m / self.range_m, 0.0, 1.0)
        return np.asarray(self.loss_at_range * ratio**self.exponent, dtype=float)

    def keep(self, sender: int, receivers: IntArray, distance_m: FloatArray) -> BoolArray:
        return self._u.take(receivers.shape[0]) >= self.loss_probability(distance_m)

    def keep_many(self, senders: IntArray, receivers: IntArray, distance_m: FloatArray,
                  counts: IntArray) -> BoolArray:
        # One draw per reception, whoever sent it: many broadcasts draw as one.
        return self.keep(-1, receivers, distance_m)


class GilbertElliottLossModel:
    """Two-state (good/bad) Markov loss per directed link, stepped once per packet on the link.

    The stationary loss rate is ``(pi_g * loss_good + pi_b * loss_bad)`` with
    ``pi_b = p_gb / (p_gb + p_bg)``; mean burst length in the bad state is ``1 / p_bg`` packets.
    A link first seen starts in its stationary distribution.
    """

    name = "gilbert_elliott"
    uses_distance = False

    def __init__(self, cfg: GilbertElliottLoss, n_robots: int, rng: np.random.Generator) -> None:
        self.cfg = cfg
        self._n = n_robots
        self._u = UniformStream(rng)
        self._bad: dict[int, bool] = {}
        self.stationary_bad = cfg.stationary_bad

    @property
    def stationary_loss(self) -> float:
        return self.cfg.stationary_loss

    def keep(self, sender: int, receivers: IntArray, distance_m: FloatArray) -> BoolArray:
        k = receivers.shape[0]
        u_state = self._u.take(k).tolist()
        u_loss = self._u.take(k).tolist()
        return self._step_links((sender * self._n + receivers).tolist(), u_state, u_loss)

    def keep_many(self, senders: IntArray, receivers: IntArray, distance_m: FloatArray,
                  counts: IntArray) -> BoolArray:
        # keep() takes a broadcast's k state draws, then its k loss draws: the same interleaving here,
        # one broadcast (run of ``counts``) after another.
        total = int(receivers.shape[0])
        u = self._u.take(2 * total)
        start = np.repeat(np.cumsum(counts) - counts, counts)  # each reception's broadcast's first
        within = np.arange(total) - start
        u_state = u[2 * start + within]
        u_loss = u[2 * start + np.repeat(counts, counts) + within]
        return self._step_links((senders * self._n + receivers).tolist(), u_state.tolist(), u_loss.tolist())

    def _step_links(self, keys: list[int], u_state: list[float], u_loss: list[float]) -> BoolArray:
        """Step each link's chain once, in order; True where its packet survives."""
        cfg = self.cfg
        out = np.empty(len(keys), dtype=bool)
        states = self._bad
        for idx, key in enumerate(keys):
            bad = states.get(key)
            if bad is None:
                bad = bool(u_state[idx] < self.stationary_bad)
            elif bad:
                bad = not (u_state[idx] < cfg.p_bad_to_good)
            else:
                bad = bool(u_state[idx] < cfg.p_good_to_bad)
            states[key] = bad
            out[idx] = u_loss[idx] >= (cfg.loss_bad if bad else cfg.loss_good)
        return out


class WindowedLossModel:
    """Loss bursts in time: in each window [start_s, end_s) of the travel clock, every reception is lost
    with that window's probability; outside the windows nothing is lost (issue #6's fault injection)."""

    name = "windowed"
    uses_distance = False

    def __init__(self, windows: Sequence[tuple[float, float, float]], clock: Callable[[], float],
                 rng: np.random.Generator) -> None:
        self.windows = tuple(windows)  # (start_s, end_s, p)
        self._clock = clock
        self._u = UniformStream(rng)

    def loss_probability(self, t_s: float) -> float:
        """The burst probability at travel-clock time ``t_s`` (the largest of overlapping windows)."""
        return max((p for start, end, p in self.windows if start <= t_s < end), default=0.0)

    def keep(self, sender: int, receivers: IntArray, distance_m: FloatArray) -> BoolArray:
        # Draw for every reception, in a burst or not, so the stream never depends on the clock.
        return self._u.take(receivers.shape[0]) >= self.loss_probability(self._clock())


class LossChain:
    """Applies models in order; a reception survives only if every model keeps it."""

    def __init__(self, models: Sequence[LossModel]) -> None:
        self.models = tuple(models)
        # A model that does not say is handed distances (the safe side).
        self.uses_distance = any(getattr(m, "uses_distance", True) for m in self.models)

    def __bool__(self) -> bool:
        return bool(self.models)

    def keep_many(self, senders: IntArray, receivers: IntArray, distance_m: FloatArray,
                  counts: IntArray) -> BoolArray:
        """:meth:`keep` for the receptions of many broadcasts at once, in send order: reception k is from
        ``senders[k]``; ``counts`` says how many receptions each broadcast has (zeros included). Every
        model must have ``keep_many`` (``Medium.batchable``) drawing what its ``keep`` would."""
        mask = np.ones(receivers.shape[0], dtype=bool)
        for model in self.models:
            mask &= model.keep_many(senders, receivers, distance_m, counts)  # type: ignore[attr-defined]
        return mask

    def keep(self, sender: int, receivers: IntArray, distance_m: FloatArray) -> BoolArray:
        if len(self.models) == 1:
            return self.models[0].keep(sender, receivers, distance_m)
        mask = np.ones(receivers.shape[0], dtype=bool)
        for model in self.models:
            # Every model draws for every candidate, lost or not, so one model's draws never depend
            # on another's outcome: switching a model on leaves the others' random streams unchanged.
            mask &= model.keep(sender, receivers, distance_m)
        return mask


def build_loss_chain(configs: Sequence[LossConfig], *, n_robots: int, range_m: float,
                     rng_for: dict[str, np.random.Generator],
                     clock: Callable[[], float] = lambda: 0.0) -> LossChain:
    """Instantiate a chain from scenario configs through the loss registry (built-ins and plug-ins alike);
    ``rng_for[name]`` gives each model its own stream. A model whose build returns None (``none``) adds
    nothing; a kind the registry does not know is an error, never dropped."""
    models: list[LossModel] = []
    for i, cfg in enumerate(configs):
        plugin = LOSS_MODELS.plugin_of(cfg, f"radio.loss.{i}")
        model = plugin.build(cfg, LossContext(n_robots, range_m, rng_for[f"radio.loss.{i}"], clock))
        if model is not None:
            models.append(model)
    return LossChain(models)


# The built-in models, registered as a plug-in's would be (netswarm.plugins).
LOSS_MODELS.register(Plugin(NoLoss, lambda cfg, ctx: None), origin="netswarm")
LOSS_MODELS.register(Plugin(BernoulliLoss, lambda cfg, ctx: BernoulliLossModel(cfg.p, ctx.rng)),
                     origin="netswarm")
LOSS_MODELS.register(Plugin(DistanceLoss, lambda cfg, ctx: DistanceLossModel(
    cfg.exponent, cfg.loss_at_range, ctx.range_m, ctx.rng)), origin="netswarm")
LOSS_MODELS.register(Plugin(GilbertElliottLoss, lambda cfg, ctx: GilbertElliottLossModel(
    cfg, ctx.n_robots, ctx.rng)), origin="netswarm")
