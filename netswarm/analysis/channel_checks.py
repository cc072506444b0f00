"""The collision channel against results nobody here wrote: pure ALOHA and non-persistent CSMA (issue #17).

N senders and one receiver (the sink, which never sends) all within range of each other; each sender
transmits packets of airtime T as a Poisson process, together at offered load G (packets per airtime).
Abramson's pure ALOHA: a packet survives when no other starts within T either side of it, probability
exp(-2G), so the throughput (the share of time the sink spends receiving packets that survive) is
S = G exp(-2G), at most 1/(2e) at G = 1/2.

With carrier sense (``radio.phy.carrier_sense``: a sender that hears the channel busy tries again after a
random back-off; a transmission is heard ``a T`` after it starts), Kleinrock and Tobagi's unslotted
non-persistent CSMA gives S = G exp(-aG) / (G (1 + 2a) + exp(-aG)), G now counting every attempt
(busy ones included): 0.815 at G = 10 with a = 0.01, against ALOHA's 0.

The experiments drive :class:`netswarm.radio.medium.Medium` itself, with the protocol model's airtime,
collisions and half-duplex (``radio.phy = "protocol"``, no capture), exactly as a run drives it: a SimPy
process per sender posts its packets, a control step every second catches the medium up and refreshes
its pairs.
"""

from __future__ import annotations

import math
from collections.abc import Generator
from dataclasses import dataclass
from typing import Any

import numpy as np
import simpy

from netswarm.radio.csma import CarrierSense
from netswarm.radio.delay import ConstantDelay
from netswarm.radio.loss import LossChain
from netswarm.radio.medium import Medium
from netswarm.radio.packets import HELLO_WIDTH
from netswarm.rng import Streams

__all__ = ["AlohaResult", "aloha_throughput", "csma_throughput", "nonpersistent_csma", "pure_aloha"]


@dataclass(frozen=True)
class AlohaResult:
    offered_load: float  # G, packets per airtime, all senders together
    throughput: float  # S measured: packets the sink received, times T, over the duration
    sent: int
    received: int

    @property
    def expected(self) -> float:
        return aloha_throughput(self.offered_load)

    @property
    def standard_error(self) -> float:
        """The binomial standard error of ``throughput`` (each packet survives or not)."""
        p = self.received / self.sent if self.sent else math.nan
        return self.throughput * math.sqrt((1.0 - p) / max(self.received, 1))


def aloha_throughput(offered_load: float) -> float:
    """Pure ALOHA's throughput S = G exp(-2G)."""
    return offered_load * math.exp(-2.0 * offered_load)


def csma_throughput(attempt_load: float, a: float) -> float:
    """Unslotted non-persistent CSMA's throughput at attempt load G and normalised sensing delay a."""
    g = attempt_load
    return g * math.exp(-a * g) / (g * (1.0 + 2.0 * a) + math.exp(-a * g))


def pure_aloha(offered_load: float, *, n_senders: int = 40, airtime_s: float = 0.01,
               duration_s: float = 600.0, seed: int = 1) -> AlohaResult:
    """Run the ALOHA experiment at offered load G; packets sent in [0, duration_s) count."""
    r, _ = _contention(offered_load, None, n_senders=n_senders, airtime_s=airtime_s,
                       duration_s=duration_s, seed=seed)
    return r


def nonpersistent_csma(new_load: float, *, a: float = 0.01, backoff_airtimes: float = 50.0,
                       n_senders: int = 40, airtime_s: float = 0.01, duration_s: float = 600.0,
                       seed: int = 1) -> AlohaResult:
    """The same experiment with carrier sense at new-packet load ``new_load`` (packets per airtime, below
    the channel's capacity); the result's ``offered_load`` is the attempt load G the senders made and
    ``expected`` is Kleinrock-Tobagi's S at that G (back-offs of mean ``backoff_airtimes`` airtimes keep
    the attempts near the Poisson stream the formula assumes)."""
    cs = CarrierSense(airtime_s=airtime_s, sense_delay_s=a * airtime_s,
                      backoff_mean_s=backoff_airtimes * airtime_s, max_attempts=2**62,
                      rng=Streams(seed).generator("radio.csma"))
    r, attempts = _contention(new_load, cs, n_senders=n_senders, airtime_s=airtime_s,
                              duration_s=duration_s, seed=seed)
    return CsmaResult(attempts * airtime_s / duration_s, r.throughput, r.sent, r.received, a)


@dataclass(frozen=True)
class CsmaResult(AlohaResult):
    a: float = 0.01  # sensing delay over airtime

    @property
    def expected(self) -> float:
        return csma_throughput(self.offered_load, self.a)


def _contention(offered_load: float, carrier_sense: CarrierSense | None, *, n_senders: int, airtime_s: float,
                duration_s: float, seed: int) -> tuple[AlohaResult, int]:
    """N Poisson senders and a sink at offered (new-packet) load G; with carrier sense or without."""
    env = simpy.Environment()
    n = n_senders + 1  # robot 0 is the sink
    rng = Streams(seed).generator("aloha")
    pos = np.zeros((n, 3))
    pos[1:, :2] = rng.uniform(-50.0, 50.0, (n_senders, 2))  # everyone within 300 m of everyone
    received = [0]

    def deliver_rows(arrival: np.ndarray, rows: np.ndarray, counts: np.ndarray,
                     receivers: np.ndarray) -> None:
        received[0] += int(np.count_nonzero(receivers == 0))

    medium = Medium(env, range_m=300.0, max_speed_mps=1.0, period_s=1.0, loss=LossChain([]),
                    delay=ConstantDelay(0.0), deliver=lambda t, h, r: None, deliver_rows=deliver_rows,
                    airtime_s=airtime_s, csma=carrier_sense)
    medium.hello_rows = lambda t, s, q: np.zeros((s.shape[0], HELLO_WIDTH))
    medium.batched = True
    alive = np.ones(n, dtype=bool)
    still = np.zeros((n, 3))
    rate_hz = offered_load / airtime_s / n_senders
    sent = [0]

    def step() -> Generator[simpy.Event, Any, None]:
        while True:
            medium.catch_up()
            medium.refresh(pos, still, alive, env.now)
            yield env.timeout(1.0)

    def sender(robot: int, gen: np.random.Generator) -> Generator[simpy.Event, Any, None]:
        seq = 0
        while True:
            yield env.timeout(float(gen.exponential(1.0 / rate_hz)))
            if env.now >= duration_s:
                return
            medium.post(robot, seq)
            sent[0] += 1
            seq += 1

    env.process(step())
    streams = Streams(seed)
    for robot in range(1, n):
        env.process(sender(robot, streams.generator("aloha.sender", robot)))
    env.run(until=duration_s + 1.0)
    medium.close(duration_s + 1.0)
    medium.settle()
    attempts = carrier_sense.attempts if carrier_sense is not None else sent[0]
    return AlohaResult(offered_load, received[0] * airtime_s / duration_s, sent[0], received[0]), attempts
