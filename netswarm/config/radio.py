"""The ``[radio]`` table: the shared medium and the HELLO protocol (paper §II, §IV-A: one HELLO a second),
the loss chain and the latency model, each entry named by its ``kind`` through the registries of
:mod:`netswarm.plugins` (built-in models here, plug-ins by entry point).
"""

from __future__ import annotations

from enum import StrEnum
from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, Field, SerializeAsAny, model_validator

from netswarm.config.base import Period
from netswarm.plugins import HELLO_FIELDS, LATENCY_MODELS, LOSS_MODELS
from netswarm.schema import (
    NonNegativeFloat,
    PluginConfig,
    PositiveFloat,
    Probability,
    _Frozen,
)


# --------------------------------------------------------------------------------------------- radio
class NoLoss(PluginConfig):
    """Every in-range packet is received."""

    kind: Literal["none"] = "none"


class BernoulliLoss(PluginConfig):
    """Each reception is lost independently with probability ``p``."""

    kind: Literal["bernoulli"] = "bernoulli"
    p: Probability


class DistanceLoss(PluginConfig):
    """Loss grows with distance: ``p_loss(d) = loss_at_range * (d / Rc) ** exponent``."""

    kind: Literal["distance"] = "distance"
    exponent: PositiveFloat = 4.0
    loss_at_range: Probability = 0.5


class GilbertElliottLoss(PluginConfig):
    """Bursty loss: a two-state Markov chain per directed link, stepped once per packet on that link."""

    kind: Literal["gilbert_elliott"] = "gilbert_elliott"
    p_good_to_bad: Probability = 0.05
    p_bad_to_good: Probability = 0.3
    loss_good: Probability = 0.0
    loss_bad: Probability = 1.0

    @property
    def stationary_bad(self) -> float:
        """pi_b = p_gb / (p_gb + p_bg): the long-run share of packets sent in the bad state."""
        denom = self.p_good_to_bad + self.p_bad_to_good
        return self.p_good_to_bad / denom if denom > 0 else 0.0

    @property
    def stationary_loss(self) -> float:
        """The long-run loss rate, pi_g * loss_good + pi_b * loss_bad."""
        pb = self.stationary_bad
        return (1.0 - pb) * self.loss_good + pb * self.loss_bad


def _loss_model(value: Any) -> PluginConfig:
    return LOSS_MODELS.validate(value)


def _latency_model(value: Any) -> PluginConfig:
    return LATENCY_MODELS.validate(value)


def _hello_field(value: Any) -> PluginConfig:
    return HELLO_FIELDS.validate(value)


# ``radio.hello_fields``: extra values every HELLO carries (netswarm.protocol.hello_fields), by kind.
HelloFieldConfig = Annotated[SerializeAsAny[PluginConfig], BeforeValidator(_hello_field)]


# A loss (latency) table is validated by the config model its ``kind`` names in the registry, built-in or
# a plug-in's (netswarm.plugins), and dumped with that model's own fields (SerializeAsAny), so run keys and
# logged scenarios carry every parameter.
LossConfig = Annotated[SerializeAsAny[PluginConfig], BeforeValidator(_loss_model)]


class ConstantLatency(PluginConfig):
    kind: Literal["constant"] = "constant"
    delay_s: NonNegativeFloat = 0.0


class UniformLatency(PluginConfig):
    kind: Literal["uniform"] = "uniform"
    low_s: NonNegativeFloat
    high_s: NonNegativeFloat

    @model_validator(mode="after")
    def _ordered(self) -> UniformLatency:
        if self.high_s < self.low_s:
            raise ValueError(f"high_s: must be >= low_s ({self.low_s})")
        return self


class ExponentialLatency(PluginConfig):
    """A fixed base delay plus an exponentially distributed queueing delay."""

    kind: Literal["exponential"] = "exponential"
    base_s: NonNegativeFloat = 0.0
    mean_s: PositiveFloat


LatencyConfig = Annotated[SerializeAsAny[PluginConfig], BeforeValidator(_latency_model)]


class RangePhy(_Frozen):
    """The paper's radio: a disc of radius ``range_m``, no airtime; a HELLO in range is heard unless the
    loss chain loses it, however many others are on the air."""

    kind: Literal["range"] = "range"


class CarrierSenseConfig(_Frozen):
    """Listen before sending (unslotted non-persistent CSMA, ``radio.csma``): a robot that hears the channel
    busy tries again after an exponential back-off of mean ``backoff_mean_s``; a transmission is heard
    from ``sense_delay_s`` after it starts (propagation and detection) to as long after it ends; after
    ``max_attempts`` busy attempts the HELLO is given up (``deferred``; none: never)."""

    sense_delay_s: NonNegativeFloat = 1e-6
    backoff_mean_s: PositiveFloat = 0.01
    max_attempts: Annotated[int, Field(ge=1, strict=True)] | None = None


class ProtocolPhy(_Frozen):
    """Airtime, collisions and half-duplex (the protocol model of wireless interference, Gupta-Kumar).

    A HELLO of ``hello_bytes`` at ``bit_rate_bps`` occupies the channel for its airtime (100 B at 1 Mb/s:
    0.8 ms) and reaches a receiver at the end of it, plus the latency model's delay. A reception fails if
    another transmission audible at the receiver (its sender within ``range_m`` of it) overlaps it in
    time (``collision``), or if the receiver is itself transmitting then (``half_duplex``). With
    ``capture_db`` set, a reception survives every overlapping transmission it is that many dB stronger
    than, the received powers following log-distance path loss with ``path_loss_exponent``.
    """

    kind: Literal["protocol"] = "protocol"
    hello_bytes: Annotated[int, Field(gt=0, strict=True)] = 100
    bit_rate_bps: PositiveFloat = 1e6
    capture_db: NonNegativeFloat | None = None
    path_loss_exponent: PositiveFloat = 3.0
    carrier_sense: CarrierSenseConfig | None = None

    @property
    def airtime_s(self) -> float:
        """How long one HELLO occupies the channel."""
        return 8.0 * self.hello_bytes / self.bit_rate_bps


class SinrPhy(_Frozen):
    """Airtime, half-duplex and reception by signal to interference-plus-noise ratio (docs/channel.md).

    Received power follows log-distance path loss, ``tx_power_dbm - reference_loss_db - 10 n log10(d / 1 m)``
    (ns-3's ``LogDistancePropagationLossModel``: n = 3, 46.6777 dB at 1 m). A reception survives when its
    power over the noise floor plus the summed power of every overlapping transmission audible at the
    receiver (within ``range_m`` of it) is at least ``sinr_threshold_db``. Alone, that is a range: the
    defaults (20 dBm, -111 dBm, 10 dB) reach 300.2 m, the paper's Rc. ``shadowing_sigma_db`` adds
    log-normal shadowing per link (:mod:`netswarm.radio.shadowing`): fixed for the run, or changing over
    ``shadowing_coherence_s``; nothing beyond ``range_m`` is heard either way.
    """

    kind: Literal["sinr"] = "sinr"
    hello_bytes: Annotated[int, Field(gt=0, strict=True)] = 100
    bit_rate_bps: PositiveFloat = 1e6
    tx_power_dbm: float = 20.0
    noise_floor_dbm: float = -111.0
    sinr_threshold_db: float = 10.0
    path_loss_exponent: PositiveFloat = 3.0
    reference_loss_db: float = 46.6777
    shadowing_sigma_db: NonNegativeFloat = 0.0
    shadowing_coherence_s: PositiveFloat | None = None
    carrier_sense: CarrierSenseConfig | None = None

    @model_validator(mode="after")
    def _coherence_needs_shadowing(self) -> SinrPhy:
        if self.shadowing_coherence_s is not None and self.shadowing_sigma_db == 0.0:
            raise ValueError("shadowing_coherence_s: needs shadowing_sigma_db > 0 (there is no shadowing "
                             "to change)")
        return self

    @property
    def airtime_s(self) -> float:
        """How long one HELLO occupies the channel."""
        return 8.0 * self.hello_bytes / self.bit_rate_bps

    @property
    def reach_m(self) -> float:
        """The distance at which a lone HELLO's SNR falls to the threshold (the link budget's range)."""
        margin_db = self.tx_power_dbm - self.reference_loss_db - self.noise_floor_dbm - self.sinr_threshold_db
        return float(10.0 ** (margin_db / (10.0 * self.path_loss_exponent)))


PhyConfig = Annotated[RangePhy | ProtocolPhy | SinrPhy, Field(discriminator="kind")]


class Channel(StrEnum):
    """What a robot's neighbour table is filled from (docs/paper-notes.md, "Ideal information").

    ``hello``: netswarm's subject — asynchronous HELLOs every ``hello_period_s`` with jitter, through the
    loss and latency chain, entries expiring after ``neighbour_timeout_s``. ``ideal``: the paper's own
    assumption — every robot knows its in-range neighbours' current state at every control round. It is
    realised with the same machinery: every robot sends a HELLO a microsecond before each control round
    (period = ``motion.control_period_s``, no jitter, no loss, no latency) and an entry lapses at the
    first round that does not refresh it. The HELLO timing fields are then not used.
    """

    HELLO = "hello"
    IDEAL = "ideal"


class RadioConfig(_Frozen):
    """The shared medium and the HELLO protocol (paper §II, §IV-A: one HELLO a second)."""

    channel: Channel = Channel.HELLO
    range_m: PositiveFloat = 300.0
    hello_period_s: Period = 1.0
    hello_jitter_s: NonNegativeFloat = 0.05
    neighbour_timeout_s: PositiveFloat = 3.5
    loss: tuple[LossConfig, ...] = ()
    latency: LatencyConfig = ConstantLatency()
    hello_fields: tuple[HelloFieldConfig, ...] = ()
    phy: PhyConfig = RangePhy()

    @model_validator(mode="after")
    def _jitter_below_period(self) -> RadioConfig:
        if self.hello_jitter_s >= self.hello_period_s:
            raise ValueError(f"hello_jitter_s: must be < hello_period_s ({self.hello_period_s})")
        if self.channel is Channel.IDEAL:
            if self.loss:
                raise ValueError("loss: must be empty when channel = 'ideal' (it loses nothing)")
            if self.latency != ConstantLatency():
                raise ValueError("latency: must be zero when channel = 'ideal'")
            if self.phy.kind != "range":
                raise ValueError("phy.kind: must be 'range' when channel = 'ideal' (its HELLOs all go out "
                                 "at the same instant)")
        kinds = [f.kind for f in self.hello_fields]
        if len(set(kinds)) < len(kinds):
            raise ValueError("hello_fields: each field kind at most once")
        return self
