"""The shared medium: who hears a broadcast, and when (after ARGoS's medium and ns-3's channel).

The medium is the only part of the radio that sees ground truth. For each HELLO it decides, in order:

1. **range** — only robots within Rc of the sender *at send time* are candidates. Between control steps
   every robot moves in a straight line (the integrator holds its velocity for one period), so the squared
   distance of a pair at offset tau into the period is the quadratic ``a + 2 b tau + c tau^2`` of its
   relative position and velocity. Once per control step the medium rebuilds a k-d tree and lists every
   pair that could come within range during the period (Rc plus twice the largest possible displacement);
   a broadcast then only evaluates its sender's short candidate list — no all-pairs scan per packet.
2. **receiver state** — a failed robot hears nothing, nor does one inside a jammed region
   (``radio.jamming``, fault injection);
3. **loss** — the loss chain (``radio.loss``);
4. **latency** — the delay model (``radio.latency``). Every reception becomes a scheduled SimPy event at
   its own arrival time; receptions of one broadcast that share an arrival time share one event.

Radios never reference each other: the medium hands arrivals to the receivers' inboxes.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import simpy
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from netswarm.radio.delay import DelayModel
from netswarm.radio.jamming import JammedRegions
from netswarm.radio.loss import LossChain
from netswarm.radio.packets import Hello

__all__ = ["ChannelCounters", "Medium", "PairSet"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

DeliverFn = Callable[[float, Hello, IntArray], None]


@dataclass
class ChannelCounters:
    """Running totals the medium keeps for the network metrics (and to check the log against).

    ``delivered`` counts receptions that arrived within the run; ``late`` those that survived range, loss
    and jamming but were due after the run's last control step (a latency longer than what was left of
    the run), which are not delivered. ``latency_sum_s`` and ``latency_max_s`` are over the delivered.
    """

    sent: int = 0
    in_range: int = 0
    delivered: int = 0
    lost_channel: int = 0
    lost_receiver_failed: int = 0
    lost_jammed: int = 0
    near_out_of_range: int = 0
    latency_sum_s: float = 0.0
    latency_max_s: float = 0.0
    late: int = 0

    @property
    def delivery_ratio(self) -> float:
        """Delivered over in range; NaN (undefined) when no reception was in range."""
        return self.delivered / self.in_range if self.in_range else math.nan

    @property
    def mean_latency_s(self) -> float:
        """Mean latency of the delivered receptions; NaN when none was delivered."""
        return self.latency_sum_s / self.delivered if self.delivered else math.nan

    @property
    def max_latency_s(self) -> float:
        """Largest latency of a delivered reception; NaN when none was delivered."""
        return self.latency_max_s if self.delivered else math.nan

    def settle_late(self, contributions: list[float], count: int) -> None:
        """Move ``count`` late receptions, whose latencies (each broadcast's ``delay * receivers``) are
        ``contributions``, from delivered to late. Summed with ``math.fsum``, so the log's replay, which
        meets them in another order, takes away exactly the same amount."""
        if count:
            self.delivered -= count
            self.late += count
            self.latency_sum_s -= math.fsum(contributions)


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
    if n <= _BRUTE_FORCE_MAX_N:
        return _candidate_pairs_all(pos, vel, t0_s, radius_m)
    und = cKDTree(pos).query_pairs(radius_m, output_type="ndarray").astype(np.int64)
    i, j = und[:, 0], und[:, 1]
    # a, b, c are symmetric in the pair (both differences flip sign), so compute them once per
    # unordered pair; np.take is several times faster than fancy indexing for row gathers.
    dp = np.take(pos, j, axis=0) - np.take(pos, i, axis=0)
    dv = np.take(vel, j, axis=0) - np.take(vel, i, axis=0)
    a_u = np.einsum("ij,ij->i", dp, dp)
    b_u = np.einsum("ij,ij->i", dp, dv)
    c_u = np.einsum("ij,ij->i", dv, dv)
    src = np.concatenate((i, j))
    dst = np.concatenate((j, i))
    order = np.argsort(src * n + dst)  # deterministic: by sender, then receiver id (keys are unique)
    src, dst = np.take(src, order), np.take(dst, order)
    a = np.take(np.concatenate((a_u, a_u)), order)
    b = np.take(np.concatenate((b_u, b_u)), order)
    c = np.take(np.concatenate((c_u, c_u)), order)
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(src, minlength=n), out=indptr[1:])
    return PairSet(t0_s, indptr, src, dst, a, b, c)


_BRUTE_FORCE_MAX_N = 64
"""Up to this many robots, testing all N(N-1) directed pairs beats building a k-d tree (measured)."""


@lru_cache(maxsize=8)
def _all_directed_pairs(n: int) -> tuple[IntArray, IntArray]:
    src, dst = np.nonzero(~np.eye(n, dtype=bool))  # row-major: sorted by sender, then receiver
    return src.astype(np.int64), dst.astype(np.int64)


def _candidate_pairs_all(pos: FloatArray, vel: FloatArray, t0_s: float, radius_m: float) -> PairSet:
    """:func:`candidate_pairs` by testing every directed pair; same pairs, same coefficients."""
    n = pos.shape[0]
    src, dst = _all_directed_pairs(n)
    dp = np.take(pos, dst, axis=0) - np.take(pos, src, axis=0)
    a = np.einsum("ij,ij->i", dp, dp)
    keep = np.flatnonzero(a <= radius_m * radius_m)
    src, dst, dp, a = np.take(src, keep), np.take(dst, keep), np.take(dp, keep, axis=0), np.take(a, keep)
    dv = np.take(vel, dst, axis=0) - np.take(vel, src, axis=0)
    b = np.einsum("ij,ij->i", dp, dv)
    c = np.einsum("ij,ij->i", dv, dv)
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(src, minlength=n), out=indptr[1:])
    return PairSet(t0_s, indptr, src, dst, a, b, c)


class Medium:
    """Range, receiver state, loss and latency for every broadcast; counts what happens."""

    def __init__(self, env: simpy.Environment, *, range_m: float, max_speed_mps: float,
                 period_s: float, loss: LossChain, delay: DelayModel, deliver: DeliverFn,
                 jam: JammedRegions | None = None, exact: bool = False) -> None:
        self.env = env
        self.jam = jam if jam else None
        # exact=True range-tests every packet individually (the reference the fast path must equal).
        self.exact = exact
        self.range_m = range_m
        self._range2 = range_m * range_m
        # Two robots can close at most 2*Vmax*period within one control period.
        self.margin_m = 2.0 * max_speed_mps * period_s * 1.01 + 1.0
        self.period_s = period_s
        self.loss = loss
        self._has_loss = bool(loss)
        self.delay = delay
        d = delay.delays(1) if delay.constant else None
        self._const_delay_s = d if isinstance(d, float) else None
        self._deliver = deliver
        self.counters = ChannelCounters()
        self.end_s = math.inf  # the run's last control step, once it is known (close)
        self._late: list[float] = []
        self._late_n = 0
        self.pairs: PairSet | None = None
        self._lists: tuple[list[int], list[int], list[float], list[float], list[float], list[bool]] | None
        self._lists = None
        self._alive = np.zeros(0, dtype=bool)
        self.observer: MediumObserver | None = None
        self._simple: list[bool] = []
        self._never: list[int] = []
        self._nptr: list[int] = []
        self._ndst = _EMPTY_I
        self._kptr: list[int] = []
        self._kdst, self._ka, self._kb2, self._kc = _EMPTY_I, _EMPTY_F, _EMPTY_F, _EMPTY_F
        self._pos0, self._vel0 = np.zeros((0, 3)), np.zeros((0, 3))

    def refresh(self, pos: FloatArray, vel: FloatArray, alive: BoolArray, t0_s: float) -> PairSet:
        """Rebuild the spatial index for the period starting at ``t0_s`` (called by the integrator)."""
        pairs = candidate_pairs(pos, vel, t0_s, self.range_m + self.margin_m)
        self.pairs = pairs
        self._alive = alive.copy()
        self._lists = None  # built on the first exact-path broadcast of the period
        if self.jam is not None or self.exact:
            # Jamming depends on where each receiver is at send time: always take the exact path.
            self._pos0, self._vel0 = pos.copy(), vel.copy()
            self._simple = [False] * alive.shape[0]
        else:
            self._classify(pairs, alive)
        return pairs

    def mark_failed(self, robot: int) -> None:
        """``robot`` failed mid-period: from now on it hears nothing (senders re-test their receivers)."""
        self._alive[robot] = False
        if self._lists is not None:
            self._lists[5][robot] = False
        pairs = self.pairs
        if pairs is not None and self._simple:
            for s in pairs.src[pairs.dst == robot].tolist():
                self._simple[s] = False

    def _classify(self, pairs: PairSet, alive: BoolArray) -> None:
        """Precompute, for the whole period, which senders' receptions need no per-packet range test.

        The squared distance of a pair is convex in tau, so a pair within range at both ends of the
        period is within range throughout, and one beyond range at both ends whose minimum is not inside
        the period never is. A sender whose every candidate is one or the other (and whose in-range
        receivers are all alive) has the same receivers whenever it broadcasts this period. A relative
        margin of 1e-12 keeps borderline pairs, where rounding could decide, on the exact path.
        """
        n = pairs.indptr.shape[0] - 1
        p = self.period_s
        a, b, c = pairs.a, pairs.b, pairs.c
        inner, outer = self._range2 * (1.0 - 1e-12), self._range2 * (1.0 + 1e-12)
        end = a + p * (2.0 * b + p * c)
        always = (a <= inner) & (end <= inner)
        # Beyond range at both ends and the minimum not inside the period: separating from the start
        # (b >= 0) or still closing at its end (b + p c <= 0). Anything else takes the exact path.
        never = (a > outer) & (end > outer) & ((b >= 0.0) | (b + p * c <= 0.0))
        settled = (always & alive[pairs.dst]) | never
        self._simple = (np.bincount(pairs.src[~settled], minlength=n) == 0).tolist()
        never_count = np.bincount(pairs.src[never], minlength=n)
        self._never = never_count.tolist()
        self._nptr = np.concatenate(([0], np.cumsum(never_count))).tolist()
        self._ndst = pairs.dst[never]  # sorted by sender, then receiver: each sender's misses in a row
        kptr = np.zeros(n + 1, dtype=np.int64)
        np.cumsum(np.bincount(pairs.src[always], minlength=n), out=kptr[1:])
        self._kptr = kptr.tolist()
        self._kdst = pairs.dst[always]
        self._ka, self._kb2, self._kc = a[always], 2.0 * b[always], c[always]

    def transmit(self, hello: Hello) -> None:
        """Broadcast ``hello`` now: decide its receivers and schedule their arrivals."""
        pairs = self.pairs
        assert pairs is not None, "Medium.refresh must run before transmit"
        ctr = self.counters
        ctr.sent += 1
        s = hello.sender
        tau = self.env.now - pairs.t0_s
        if self._simple[s]:
            # Fast path: this period's receivers of s are known without a range test.
            obs = self.observer
            ctr.near_out_of_range += self._never[s]
            if obs is not None and self._never[s]:
                k0 = self._nptr[s]
                obs.on_loss(self.env.now, hello, self._ndst[k0:k0 + self._never[s]],
                            LossReason.OUT_OF_RANGE)
            j0, j1 = self._kptr[s], self._kptr[s + 1]
            if obs is None:
                if j0 == j1:
                    return
                if not self._has_loss and self._const_delay_s is not None:
                    # The perfect-network case: every candidate hears it, after the one latency.
                    ctr.in_range += j1 - j0
                    self._deliver_after(self._const_delay_s, hello, self._kdst[j0:j1])
                    return
            ctr.in_range += j1 - j0
            distance = _EMPTY_F
            if obs is not None or self.loss.uses_distance:
                d2 = self._ka[j0:j1] + tau * (self._kb2[j0:j1] + tau * self._kc[j0:j1])
                distance = np.sqrt(np.maximum(d2, 0.0))
            self._lose_and_deliver(hello, self._kdst[j0:j1], distance)
            return
        self._transmit_exact(hello, tau)

    def _transmit_exact(self, hello: Hello, tau: float) -> None:
        """The per-packet path: range-test every candidate at send time, report every loss."""
        if self._lists is None:
            # Per-broadcast work touches ~6 candidates: plain Python lists beat numpy's per-call cost.
            p = self.pairs
            assert p is not None
            self._lists = (p.indptr.tolist(), p.dst.tolist(), p.a.tolist(), (2.0 * p.b).tolist(),
                           p.c.tolist(), self._alive.tolist())
        indptr, dst, a, b2, c, alive = self._lists
        now = self.env.now
        ctr = self.counters
        s = hello.sender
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
        receivers = np.array(recv, dtype=np.int64)
        distance = np.sqrt(np.maximum(np.array(d2s), 0.0))
        if self.jam is not None and receivers.shape[0]:
            jammed = self.jam.jammed(self._pos0[receivers] + self._vel0[receivers] * tau)
            if jammed.any():
                ctr.lost_jammed += int(jammed.sum())
                if obs is not None:
                    obs.on_loss(now, hello, receivers[jammed], LossReason.JAMMED)
                receivers, distance = receivers[~jammed], distance[~jammed]
        self._lose_and_deliver(hello, receivers, distance)

    def _lose_and_deliver(self, hello: Hello, receivers: IntArray, distance: FloatArray) -> None:
        """Apply the loss chain to in-range, live ``receivers``; schedule the survivors' arrivals.

        ``distance`` may be empty when neither the loss chain nor an observer needs it.
        """
        now = self.env.now
        ctr = self.counters
        obs = self.observer
        if receivers.shape[0] and self._has_loss:
            keep = self.loss.keep(hello.sender, receivers, distance)
            n_keep = int(np.count_nonzero(keep))
            if n_keep < receivers.shape[0]:
                ctr.lost_channel += receivers.shape[0] - n_keep
                if obs is not None:
                    obs.on_loss(now, hello, receivers[~keep], LossReason.CHANNEL)
                receivers = receivers[keep]
                if distance.shape[0]:
                    distance = distance[keep]
        n = receivers.shape[0]
        if n == 0:
            if obs is not None:
                obs.on_transmit(now, hello, _EMPTY_I, _EMPTY_F, _EMPTY_F)
            return
        delays = self._const_delay_s if self._const_delay_s is not None else self.delay.delays(n)
        if isinstance(delays, float):
            self._deliver_after(delays, hello, receivers)
            if obs is not None:
                obs.on_transmit(now, hello, receivers, distance, np.full(n, delays))
            return
        ctr.delivered += n
        ctr.latency_sum_s += float(delays.sum())
        for d, r in zip(delays.tolist(), receivers.tolist(), strict=True):
            self._schedule(d, hello, np.array([r], dtype=np.int64))
        if obs is not None:
            obs.on_transmit(now, hello, receivers, distance, delays)

    def _deliver_after(self, delay_s: float, hello: Hello, receivers: IntArray) -> None:
        """Every one of ``receivers`` gets ``hello`` after the same ``delay_s``: count and schedule it."""
        ctr = self.counters
        n = receivers.shape[0]
        ctr.delivered += n
        ctr.latency_sum_s += delay_s * n
        self._schedule(delay_s, hello, receivers)

    def _schedule(self, delay_s: float, hello: Hello, receivers: IntArray) -> None:
        """Hand ``receivers`` over after ``delay_s`` (counted as delivered already; see :meth:`_arrive`)."""
        if delay_s == 0.0:
            # Zero latency: hand over at once; an event would only re-enter the same instant. The run's
            # end is never before now, and 0 never raises the largest latency.
            self._deliver(self.env.now, hello, receivers)
            return
        ev = self.env.timeout(delay_s)
        arrive = self._arrive
        ev.callbacks.append(lambda e: arrive(e.env.now, delay_s, hello, receivers))

    def _arrive(self, now: float, delay_s: float, hello: Hello, receivers: IntArray) -> None:
        """A reception due now: delivered if the run is still on, else late (:meth:`settle`)."""
        if now > self.end_s:
            self._late.append(delay_s * receivers.shape[0])
            self._late_n += receivers.shape[0]
            return
        ctr = self.counters
        if delay_s > ctr.latency_max_s:
            ctr.latency_max_s = delay_s
        self._deliver(now, hello, receivers)

    def close(self, end_s: float) -> None:
        """The run ended at its control step at ``end_s``: receptions due later are not delivered."""
        self.end_s = end_s

    def settle(self) -> ChannelCounters:
        """After the event queue has run dry: take the late receptions out of the delivered counts."""
        self.counters.settle_late(self._late, self._late_n)
        self._late, self._late_n = [], 0
        return self.counters


class LossReason:
    OUT_OF_RANGE = "out_of_range"
    RECEIVER_FAILED = "receiver_failed"
    CHANNEL = "channel"
    JAMMED = "jammed"


class MediumObserver:
    """Hooks the recorder uses to see every transmission and loss; the default does nothing."""

    def on_transmit(self, t_s: float, hello: Hello, receivers: IntArray, distance_m: FloatArray,
                    latency_s: FloatArray) -> None:
        """``receivers`` are the successful receptions, each arriving at ``t_s + latency_s``."""

    def on_loss(self, t_s: float, hello: Hello, receivers: IntArray, reason: str) -> None:
        """Receptions of ``hello`` destroyed for ``reason``."""


_EMPTY_I = np.zeros(0, dtype=np.int64)
_EMPTY_F = np.zeros(0, dtype=np.float64)
