"""The shared medium: who hears a broadcast, and when (after ARGoS's medium and ns-3's channel).

The medium is the only part of the radio that sees ground truth. For each HELLO it decides, in order:

1. **range** — only robots within Rc of the sender *at send time* are candidates. Between control steps
   every robot moves in a straight line (the integrator holds its velocity for one period), so the squared
   distance of a pair at offset tau into the period is the quadratic ``a + 2 b tau + c tau^2`` of its
   relative position and velocity. Once per control step the medium rebuilds a k-d tree and lists every
   pair that could come within range during the period (Rc plus twice the largest possible displacement);
   a broadcast then only evaluates its sender's short candidate list — no all-pairs scan per packet.
2. **receiver state** — a failed robot hears nothing;
3. **loss** — the loss chain (``radio.loss``);
4. **latency** — the delay model (``radio.latency``). Every reception becomes a scheduled SimPy event at
   its own arrival time; receptions of one broadcast that share an arrival time share one event.

Radios never reference each other: the medium hands arrivals to the receivers' inboxes.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import simpy
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from netswarm.radio.delay import DelayModel
from netswarm.radio.loss import LossChain
from netswarm.radio.packets import Hello

__all__ = ["ChannelCounters", "Medium", "PairSet"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

DeliverFn = Callable[[float, Hello, IntArray], None]


@dataclass
class ChannelCounters:
    """Running totals the medium keeps for the network metrics (and to check the log against)."""

    sent: int = 0
    in_range: int = 0
    delivered: int = 0
    lost_channel: int = 0
    lost_receiver_failed: int = 0
    near_out_of_range: int = 0
    latency_sum_s: float = 0.0
    latency_max_s: float = 0.0

    @property
    def delivery_ratio(self) -> float:
        return self.delivered / self.in_range if self.in_range else 1.0

    @property
    def mean_latency_s(self) -> float:
        return self.latency_sum_s / self.delivered if self.delivered else 0.0


@dataclass(frozen=True)
class PairSet:
    """Directed candidate pairs for one control period, grouped by sender (CSR layout).

    ``dst[indptr[s]:indptr[s+1]]`` are the robots that may come within range of ``s``; ``a, b, c`` are
    the coefficients of their squared distance ``a + 2 b tau + c tau^2``.
    """

    t0_s: float
    indptr: IntArray
    src: IntArray
    dst: IntArray
    a: FloatArray
    b: FloatArray
    c: FloatArray

    def true_pairs(self, range_m: float) -> tuple[IntArray, IntArray, FloatArray]:
        """Directed pairs within range at ``t0_s`` and their distances."""
        m = self.a <= range_m * range_m
        return self.src[m], self.dst[m], np.sqrt(self.a[m])


def candidate_pairs(pos: FloatArray, vel: FloatArray, t0_s: float, radius_m: float) -> PairSet:
    """All directed pairs within ``radius_m`` at ``t0_s``, with their relative-motion coefficients."""
    n = pos.shape[0]
    if n < 2:
        empty_i = np.zeros(0, dtype=np.int64)
        empty_f = np.zeros(0)
        return PairSet(t0_s, np.zeros(n + 1, dtype=np.int64), empty_i, empty_i, empty_f, empty_f, empty_f)
    und = cKDTree(pos).query_pairs(radius_m, output_type="ndarray").astype(np.int64)
    src = np.concatenate((und[:, 0], und[:, 1]))
    dst = np.concatenate((und[:, 1], und[:, 0]))
    order = np.lexsort((dst, src))  # deterministic: by sender, then receiver id
    src, dst = src[order], dst[order]
    dp = pos[dst] - pos[src]
    dv = vel[dst] - vel[src]
    a = np.einsum("ij,ij->i", dp, dp)
    b = np.einsum("ij,ij->i", dp, dv)
    c = np.einsum("ij,ij->i", dv, dv)
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(src, minlength=n), out=indptr[1:])
    return PairSet(t0_s, indptr, src, dst, a, b, c)


class Medium:
    """Range, receiver state, loss and latency for every broadcast; counts what happens."""

    def __init__(self, env: simpy.Environment, *, range_m: float, max_speed_mps: float,
                 period_s: float, loss: LossChain, delay: DelayModel, deliver: DeliverFn) -> None:
        self.env = env
        self.range_m = range_m
        self._range2 = range_m * range_m
        # Two robots can close at most 2*Vmax*period within one control period.
        self.margin_m = 2.0 * max_speed_mps * period_s * 1.01 + 1.0
        self.loss = loss
        self.delay = delay
        self._deliver = deliver
        self.counters = ChannelCounters()
        self.pairs: PairSet | None = None
        self._lists: tuple[list[int], list[int], list[float], list[float], list[float], list[bool]] = (
            [], [], [], [], [], [])
        self.observer: MediumObserver | None = None

    def refresh(self, pos: FloatArray, vel: FloatArray, alive: BoolArray, t0_s: float) -> PairSet:
        """Rebuild the spatial index for the period starting at ``t0_s`` (called by the integrator)."""
        pairs = candidate_pairs(pos, vel, t0_s, self.range_m + self.margin_m)
        self.pairs = pairs
        # Per-broadcast work touches ~6 candidates: plain Python lists beat numpy's per-call overhead.
        self._lists = (pairs.indptr.tolist(), pairs.dst.tolist(), pairs.a.tolist(),
                       (2.0 * pairs.b).tolist(), pairs.c.tolist(), alive.tolist())
        return pairs

    def transmit(self, hello: Hello) -> None:
        """Broadcast ``hello`` now: decide its receivers and schedule their arrivals."""
        pairs = self.pairs
        assert pairs is not None, "Medium.refresh must run before transmit"
        indptr, dst, a, b2, c, alive = self._lists
        now = self.env.now
        ctr = self.counters
        ctr.sent += 1
        s = hello.sender
        tau = now - pairs.t0_s
        r2 = self._range2
        obs = self.observer
        recv: list[int] = []
        d2s: list[float] = []
        missed: list[int] = []
        failed: list[int] = []
        for j in range(indptr[s], indptr[s + 1]):
            d2 = a[j] + tau * (b2[j] + tau * c[j])
            if d2 > r2:
                missed.append(dst[j])
            elif alive[dst[j]]:
                recv.append(dst[j])
                d2s.append(d2)
            else:
                failed.append(dst[j])
        ctr.near_out_of_range += len(missed)
        ctr.in_range += len(recv) + len(failed)
        ctr.lost_receiver_failed += len(failed)
        if obs is not None:
            if missed:
                obs.on_loss(now, hello, np.array(missed, dtype=np.int64), LossReason.OUT_OF_RANGE)
            if failed:
                obs.on_loss(now, hello, np.array(failed, dtype=np.int64), LossReason.RECEIVER_FAILED)
        if not recv:
            if obs is not None:
                obs.on_transmit(now, hello, _EMPTY_I, _EMPTY_F, _EMPTY_F)
            return
        receivers = np.array(recv, dtype=np.int64)
        distance = np.sqrt(np.maximum(np.array(d2s), 0.0))
        if self.loss:
            keep = self.loss.keep(s, receivers, distance)
            n_keep = int(np.count_nonzero(keep))
            if n_keep < receivers.shape[0]:
                ctr.lost_channel += receivers.shape[0] - n_keep
                if obs is not None:
                    obs.on_loss(now, hello, receivers[~keep], LossReason.CHANNEL)
                receivers, distance = receivers[keep], distance[keep]
        n = receivers.shape[0]
        if n == 0:
            if obs is not None:
                obs.on_transmit(now, hello, _EMPTY_I, _EMPTY_F, _EMPTY_F)
            return
        ctr.delivered += n
        delays = self.delay.delays(n)
        if isinstance(delays, float):
            ctr.latency_sum_s += delays * n
            if delays > ctr.latency_max_s:
                ctr.latency_max_s = delays
            self._schedule(delays, hello, receivers)
            if obs is not None:
                obs.on_transmit(now, hello, receivers, distance, np.full(n, delays))
            return
        ctr.latency_sum_s += float(delays.sum())
        ctr.latency_max_s = max(ctr.latency_max_s, float(delays.max()))
        for d, r in zip(delays.tolist(), receivers.tolist(), strict=True):
            self._schedule(d, hello, np.array([r], dtype=np.int64))
        if obs is not None:
            obs.on_transmit(now, hello, receivers, distance, delays)

    def _schedule(self, delay_s: float, hello: Hello, receivers: IntArray) -> None:
        if delay_s == 0.0:
            # Zero latency: hand over at once; an event would only re-enter the same instant.
            self._deliver(self.env.now, hello, receivers)
            return
        ev = self.env.timeout(delay_s)
        deliver = self._deliver
        ev.callbacks.append(lambda e: deliver(e.env.now, hello, receivers))


class LossReason:
    OUT_OF_RANGE = "out_of_range"
    RECEIVER_FAILED = "receiver_failed"
    CHANNEL = "channel"


class MediumObserver:
    """Hooks the recorder uses to see every transmission and loss; the default does nothing."""

    def on_transmit(self, t_s: float, hello: Hello, receivers: IntArray, distance_m: FloatArray,
                    latency_s: FloatArray) -> None:
        """``receivers`` are the successful receptions, each arriving at ``t_s + latency_s``."""

    def on_loss(self, t_s: float, hello: Hello, receivers: IntArray, reason: str) -> None:
        """Receptions of ``hello`` destroyed for ``reason``."""


_EMPTY_I = np.zeros(0, dtype=np.int64)
_EMPTY_F = np.zeros(0, dtype=np.float64)
