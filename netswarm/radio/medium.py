"""The shared medium: who hears a broadcast, and when (after ARGoS's medium and ns-3's channel).

The medium is the only part of the radio that sees ground truth. For each HELLO it decides, in order:

1. **range** — only robots within Rc of the sender *at send time* are candidates (``radio.pairs``: the
   pairs that may come within range this control period, with their distance as a function of time);
2. **receiver state** — a failed robot hears nothing, nor does one inside a jammed region
   (``radio.jamming``, fault injection);
3. **loss** — the loss chain (``radio.loss``);
4. **latency** — the delay model (``radio.latency``). Every reception arrives at its own time.

Two ways to the same receptions. The per-packet path (:meth:`Medium.transmit`) decides each HELLO as it
is sent and schedules its arrivals as SimPy events; a log (the observer) or jammed regions take it, and
``exact=True`` range-tests every packet (the reference). The batched path (:meth:`Medium.post`, then
:meth:`Medium.catch_up`; ``radio.batch``) queues each HELLO as it is sent and decides a control period's
queue together in numpy, for any loss chain whose models can draw for many HELLOs at once.

Radios never reference each other: the medium hands arrivals to the receivers' inboxes.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import simpy
from numpy.typing import NDArray

from netswarm.radio.batch import Arrivals, HelloQueue, InFlight, add_latencies, candidate_distances, split_due
from netswarm.radio.counters import ChannelCounters
from netswarm.radio.csma import CarrierSense
from netswarm.radio.delay import DelayModel
from netswarm.radio.jamming import JammedRegions
from netswarm.radio.loss import LossChain
from netswarm.radio.packets import Hello
from netswarm.radio.pairs import PairIndex, PairSet
from netswarm.radio.phy import (
    LinkBudget,
    Transmissions,
    interference_losses,
    overlapping,
    sinr_losses,
)

__all__ = ["BatchLosses", "LossReason", "Medium", "MediumObserver"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]

PAIR_SKIN_FRACTION = 0.25
"""The candidate-pair list's skin, as a fraction of the range (``radio.pairs.PairIndex``)."""

DeliverFn = Callable[[float, Hello, IntArray], None]
DeliverRowsFn = Callable[[FloatArray, FloatArray, IntArray, IntArray], None]
HelloRowsFn = Callable[[FloatArray, IntArray, IntArray], FloatArray]


class Medium:
    """Range, receiver state, loss and latency for every broadcast; counts what happens."""

    def __init__(self, env: simpy.Environment, *, range_m: float, max_speed_mps: float,
                 period_s: float, loss: LossChain, delay: DelayModel, deliver: DeliverFn,
                 jam: JammedRegions | None = None, exact: bool = False,
                 deliver_rows: DeliverRowsFn | None = None, airtime_s: float = 0.0,
                 capture_db: float | None = None, path_loss_exponent: float = 3.0,
                 budget: LinkBudget | None = None, csma: CarrierSense | None = None) -> None:
        self.env = env
        self.jam = jam if jam else None
        # exact=True range-tests every packet individually (the reference the fast path must equal).
        self.exact = exact
        self.range_m = range_m
        self._range2 = range_m * range_m
        # Two robots can close at most 2*Vmax*period within one control period.
        self.margin_m = 2.0 * max_speed_mps * period_s * 1.01 + 1.0
        self.period_s = period_s
        # The candidate pairs, kept across steps with a skin of a quarter of the range: at 20 m/s and
        # 0.5 s steps the k-d tree is rebuilt about every four steps (measured cheaper than every step
        # from N = 1000; pairs equal candidate_pairs' either way).
        self._index = PairIndex(range_m + self.margin_m, skin_m=PAIR_SKIN_FRACTION * range_m)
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
        # ---- the batched path (radio.batch)
        self._deliver_rows = deliver_rows
        # The HELLOs' fields, (M, len(Hello._fields)), from their send times, senders and sequence
        # numbers: the robots' side builds them (what a HELLO advertises is not the medium's business).
        self.hello_rows: HelloRowsFn | None = None
        self._queue = HelloQueue()
        self._flight = InFlight()
        self._period = 0  # control periods begun (refreshes): the arrivals' tie rule
        self._b2 = _EMPTY_F
        # ---- airtime, collisions and half-duplex (radio.phy; 0 s: the paper's disc)
        self._airtime_s = airtime_s
        self._capture_db = capture_db
        self._path_loss_exponent = path_loss_exponent
        self._budget = budget  # SINR reception instead of the collision rule (radio.phy = "sinr")
        self._csma = csma  # carrier sense before sending (radio.phy.carrier_sense)
        self._undecided: list[_Heard] = []  # sensed, waiting for their airtime to end
        self._tx = Transmissions.empty()  # recent transmissions, the interferers
        self._tx_first = 0  # the running number of self._tx's first transmission
        self._tx_count = 0
        # Set (by the run) once HELLOs come through post(): the per-packet precomputation is then skipped.
        self.batched = False

    @property
    def batchable(self) -> bool:
        """Whether :meth:`post` may be used (:meth:`unbatchable_reason` says why not)."""
        return self.unbatchable_reason() is None

    def unbatchable_reason(self) -> str | None:
        """Why the batched path cannot take this medium's HELLOs, or None: it needs no per-packet
        reference, no jamming, an observer (log) that takes batches, a row builder and a receiver for
        rows, and every loss model able to draw for many HELLOs at once (``keep_many``)."""
        if self.exact:
            return "the per-packet reference (exact=True) decides each HELLO alone"
        if self.jam is not None:
            return "jammed regions are decided per packet"
        if self.observer is not None and not self.observer.batched:
            return "the recorder takes HELLOs one at a time"
        if self.hello_rows is None or self._deliver_rows is None:
            return "nothing builds HELLO rows or takes them"
        per_packet = [getattr(m, "name", type(m).__name__) for m in self.loss.models
                      if not hasattr(m, "keep_many")]
        if per_packet:
            return f"loss model {', '.join(per_packet)} cannot decide many HELLOs at once (no keep_many)"
        return None

    def refresh(self, pos: FloatArray, vel: FloatArray, alive: BoolArray, t0_s: float) -> PairSet:
        """Rebuild the spatial index for the period starting at ``t0_s`` (called by the integrator)."""
        assert not self._queue, "Medium.catch_up must run before refresh"
        pairs = self._index.pairs(pos, vel, t0_s)
        self.pairs = pairs
        self._period += 1
        self._alive = alive.copy()
        self._lists = None  # built on the first exact-path broadcast of the period
        if self.batched:
            self._b2 = 2.0 * pairs.b  # post() and catch_up() need only this, the pairs and who is alive
        elif self.jam is not None or self.exact:
            # Jamming depends on where each receiver is at send time: always take the exact path.
            self._pos0, self._vel0 = pos.copy(), vel.copy()
            self._simple = [False] * alive.shape[0]
        else:
            self._classify(pairs, alive)
        return pairs

    def mark_failed(self, robot: int) -> None:
        """``robot`` failed mid-period: from now on it hears nothing (senders re-test their receivers)."""
        self.catch_up()  # HELLOs sent before the failure were heard by it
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
        assert not self.batched, "a batched medium takes HELLOs through post()"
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

    # ------------------------------------------------------------------------------- batched path
    def post(self, sender: int, seq: int) -> None:
        """HELLO ``seq`` of ``sender`` goes out now; it is decided at the next :meth:`catch_up`."""
        assert self.batched, "post() needs Medium.batched (set when Medium.batchable)"
        q = self._queue
        q.t_s.append(self.env._now)  # SimPy's clock itself: the property costs a call per HELLO
        q.sender.append(sender)
        q.seq.append(seq)

    def catch_up(self, *, final: bool = False) -> None:
        """Decide every HELLO posted since the last call, and hand over the receptions due by now.

        Called at each control step before the world moves on, before a failure, and before the
        counters are read mid-run; calling it more often changes nothing. ``final``: the run is over and
        nothing more will be sent, so HELLOs still on the air (or waiting to be) are decided too.
        """
        now = self.env.now
        if self._flight:
            for block in self._flight.pop_due(now, self._period):
                self._hand_over(block)
        if self._airtime_s > 0.0:
            self._catch_up_airtime(now, final=final)
            return
        if self._queue:
            block = self._decide_queue()
            due, later = split_due(block, now, self._period)
            if due is not None:
                self._hand_over(due)
            if later is not None:
                self._flight.add(later)

    def _decide_queue(self) -> Arrivals:
        """Range, receiver state, loss and latency for every queued HELLO, in the order sent: the same
        tests, the same draws and the same counter updates as :meth:`transmit` of each in turn."""
        return self._finish(self._sense_queue())

    def _catch_up_airtime(self, now: float, *, final: bool) -> None:
        """Sense the queue (its own period's ranges), then decide every HELLO whose airtime has ended by
        now (all of them at the run's end) against every transmission overlapping it (radio.phy)."""
        heard: _Heard | None = None
        if self._csma is not None:
            # Carrier sense first: a HELLO goes on the air at the first attempt that hears the channel
            # idle (radio.csma); the attempts not yet due wait for the next step.
            if self._queue:
                assert self.hello_rows is not None
                t, senders, seqs = self._queue.take()
                self._csma.offer(t, senders, self.hello_rows(t, senders, seqs))
            sent = self._csma.send_due(math.inf if final else now, self._hears)
            self.counters.deferred += int(sent.given_up_t_s.shape[0])
            if self.observer is not None and sent.given_up_t_s.shape[0]:
                self.observer.on_deferred(sent.given_up_t_s, sent.given_up_rows)
            if sent.t_s.shape[0]:
                heard = self._sense(sent.t_s, sent.senders, sent.rows)
        elif self._queue:
            heard = self._sense_queue()
        if heard is not None:
            self._undecided.append(heard)
            self._tx = self._tx.append(heard.audible)
            self._tx_count += heard.t_s.shape[0]
        if not self._undecided:
            return
        waiting = _Heard.concat(self._undecided)
        first_id = self._tx_count - waiting.t_s.shape[0]  # undecided HELLOs are the newest transmissions
        ready = np.ones(waiting.t_s.shape[0], dtype=bool) if final else waiting.t_s + self._airtime_s <= now
        if not ready.any():
            self._undecided = [waiting]
            return
        # Stored transmissions: every one since the oldest that can still overlap an undecided HELLO.
        which = np.flatnonzero(ready) + (first_id - self._tx_first)
        h, g = overlapping(self._tx.t_s, which, self._airtime_s)
        decide = waiting.select(ready)
        rx_store = which[decide.hello_of]
        n = self._alive.shape[0]
        ctr = self.counters
        if self._budget is None:
            half_duplex, collided = interference_losses(
                self._tx, h, g, rx_store, decide.receivers, decide.distance_m, n,
                capture_db=self._capture_db, path_loss_exponent=self._path_loss_exponent)
            reason = LossReason.COLLISION
            ctr.lost_collision += int(np.count_nonzero(collided))
        else:
            half_duplex, collided = sinr_losses(self._tx, h, g, rx_store, decide.receivers,
                                                decide.distance_m, n, self._budget)
            reason = LossReason.BELOW_SINR
            ctr.lost_below_sinr += int(np.count_nonzero(collided))
        ctr.lost_half_duplex += int(np.count_nonzero(half_duplex))
        if self.observer is not None:
            decide.lost.append((decide.hello_of[half_duplex], decide.receivers[half_duplex],
                                _RANK[LossReason.HALF_DUPLEX]))
            decide.lost.append((decide.hello_of[collided], decide.receivers[collided], _RANK[reason]))
        block = self._finish(decide.receptions(~(half_duplex | collided)))
        due, later = split_due(block, now, self._period)
        if due is not None:
            self._hand_over(due)
        if later is not None:
            self._flight.add(later)
        self._undecided = [waiting.select(~ready)] if not ready.all() else []
        # Transmissions older than 2 airtimes before now overlap nothing still undecided.
        old = self._tx.t_s <= now - 2.0 * self._airtime_s
        old[first_id - self._tx_first + np.flatnonzero(~ready)] = False
        n_old = int(np.argmin(old)) if not old.all() else old.shape[0]  # a prefix: times are sorted
        if n_old:
            keep = np.zeros(old.shape[0], dtype=bool)
            keep[n_old:] = True
            self._tx = self._tx.select(keep)
            self._tx_first += n_old

    def _sense_queue(self) -> _Heard:
        """The queued HELLOs' fields and who is in range of each and alive, at its own send time (from
        this period's pairs); counts what was sent, in range, out of range and lost to failed receivers."""
        assert self.hello_rows is not None
        t, senders, seqs = self._queue.take()
        return self._sense(t, senders, self.hello_rows(t, senders, seqs))

    def _hears(self, robot: int, sender: int, t_s: float) -> bool:
        """Whether ``robot`` is within range of ``sender`` at ``t_s`` (carrier sense; this period's pairs,
        their straight-line motion carried back over the airtime for a transmission begun just before)."""
        pairs = self.pairs
        assert pairs is not None
        j0, j1 = int(pairs.indptr[robot]), int(pairs.indptr[robot + 1])
        j = j0 + int(np.searchsorted(pairs.dst[j0:j1], sender))
        if j >= j1 or int(pairs.dst[j]) != sender:
            return False
        tau = t_s - pairs.t0_s
        return float(pairs.a[j] + tau * (self._b2[j] + tau * pairs.c[j])) <= self._range2

    def _sense(self, t: FloatArray, senders: IntArray, rows: FloatArray) -> _Heard:
        """:meth:`_sense_queue` for HELLOs on the air at ``t`` with fields ``rows``."""
        pairs = self.pairs
        assert pairs is not None, "Medium.refresh must run before transmit"
        m = senders.shape[0]
        ctr = self.counters
        ctr.sent += m
        hello_of, dst, d2 = candidate_distances(pairs.indptr, senders, t, pairs.t0_s, pairs.a, self._b2,
                                                pairs.c, pairs.dst)
        in_range = d2 <= self._range2
        hear = in_range & self._alive.take(dst)
        n_in, n_hear = int(np.count_nonzero(in_range)), int(np.count_nonzero(hear))
        ctr.near_out_of_range += int(d2.shape[0]) - n_in
        ctr.in_range += n_in
        ctr.lost_receiver_failed += n_in - n_hear
        lost: list[tuple[IntArray, IntArray, int]] = []  # (HELLO, receiver, reason rank), for the log
        if self.observer is not None:
            lost.append((hello_of[~in_range], dst[~in_range], _RANK[LossReason.OUT_OF_RANGE]))
            failed = in_range & ~hear
            lost.append((hello_of[failed], dst[failed], _RANK[LossReason.RECEIVER_FAILED]))
        airtime = self._airtime_s > 0.0
        need_distance = airtime or self.observer is not None or (self._has_loss and self.loss.uses_distance)
        distance = np.sqrt(np.maximum(d2, 0.0)) if need_distance else d2
        audible = Transmissions.empty()
        if airtime:
            counts = np.bincount(hello_of[in_range], minlength=m)
            audible = Transmissions(t, senders, np.concatenate(([0], np.cumsum(counts))).astype(np.int64),
                                    dst[in_range], distance[in_range])
        return _Heard(t, senders, rows, hello_of[hear], dst[hear],
                      distance[hear] if need_distance else _EMPTY_F, lost, audible)

    def _finish(self, heard: _Heard) -> Arrivals:
        """The loss chain and the latency model for HELLOs whose receptions are otherwise settled, in
        send order; reports them to the log. Arrivals come ``airtime + delay`` after sending."""
        t, senders, rows = heard.t_s, heard.senders, heard.rows
        hello_of, dst, distance, lost = heard.hello_of, heard.receivers, heard.distance_m, heard.lost
        m = senders.shape[0]
        ctr = self.counters
        obs = self.observer
        if self._has_loss and dst.shape[0]:
            keep = self.loss.keep_many(senders.take(hello_of), dst, distance,
                                       np.bincount(hello_of, minlength=m))
            n_keep = int(np.count_nonzero(keep))
            ctr.lost_channel += int(dst.shape[0]) - n_keep
            if n_keep < dst.shape[0]:
                if obs is not None:
                    lost.append((hello_of[~keep], dst[~keep], _RANK[LossReason.CHANNEL]))
                    distance = distance[keep]
                hello_of, dst = hello_of[keep], dst[keep]
        counts = np.bincount(hello_of, minlength=m)
        heard_by = np.flatnonzero(counts)
        if self._const_delay_s is not None:
            # The latency a reception reports is its airtime (none on the paper's disc) plus the delay.
            lat = self._const_delay_s + self._airtime_s if self._airtime_s > 0.0 else self._const_delay_s
            n = counts[heard_by]
            ctr.delivered += int(dst.shape[0])
            ctr.latency_sum_s = add_latencies(ctr.latency_sum_s, lat, n)  # as each broadcast adds its own
            block = Arrivals(t[heard_by] + lat, np.full(heard_by.shape[0], lat), rows[heard_by], n, dst,
                             self._period)
            latency = np.full(dst.shape[0], lat)
        else:
            block = self._draw_delays(t, rows, heard_by, counts[heard_by], dst)
            latency = np.repeat(block.delay_s, block.counts)
        if obs is not None:
            obs.on_batch(t, rows, counts, dst, distance, latency, _batch_losses(lost))
        return block

    def _draw_delays(self, t: FloatArray, rows: FloatArray, heard: IntArray, n: IntArray,
                     dst: IntArray) -> Arrivals:
        """A random latency model's draws, one call per broadcast as :meth:`transmit` makes them: a
        broadcast whose model returns one delay arrives whole; otherwise each reception on its own."""
        ctr = self.counters
        arr: list[FloatArray] = []
        dly: list[FloatArray] = []
        rix: list[IntArray] = []
        cnt: list[IntArray] = []
        for h, k in zip(heard.tolist(), n.tolist(), strict=True):
            delays = self.delay.delays(k)
            if self._airtime_s > 0.0:
                delays = delays + self._airtime_s
            ctr.delivered += k
            if isinstance(delays, float):
                ctr.latency_sum_s += delays * k
                arr.append(np.array([t[h] + delays]))
                dly.append(np.array([delays]))
                rix.append(np.array([h]))
                cnt.append(np.array([k]))
            else:
                ctr.latency_sum_s += float(delays.sum())
                arr.append(t[h] + delays)
                dly.append(np.asarray(delays, dtype=np.float64))
                rix.append(np.full(k, h))
                cnt.append(np.ones(k, dtype=np.int64))
        if not arr:
            return Arrivals(_EMPTY_F, _EMPTY_F, rows[:0], _EMPTY_I, dst, self._period)
        return Arrivals(np.concatenate(arr), np.concatenate(dly), rows[np.concatenate(rix)],
                        np.concatenate(cnt), dst, self._period)

    def _hand_over(self, block: Arrivals) -> None:
        """Receptions due: into the receivers' inboxes (the run's end decides what still counts)."""
        if block.size == 0:
            return
        late = block.arrival_s > self.end_s
        if late.any():
            self._late.extend((block.delay_s[late] * block.counts[late]).tolist())
            self._late_n += int(block.counts[late].sum())
            block = block.select(~late)
            if block.size == 0:
                return
        top = float(block.delay_s.max())
        if top > self.counters.latency_max_s:
            self.counters.latency_max_s = top
        assert self._deliver_rows is not None
        self._deliver_rows(block.arrival_s, block.rows, block.counts, block.receivers)

    def close(self, end_s: float) -> None:
        """The run ended at its control step at ``end_s``: receptions due later are not delivered."""
        self.end_s = end_s

    def settle(self) -> ChannelCounters:
        """After the event queue has run dry: take the late receptions out of the delivered counts."""
        self.catch_up(final=True)
        for block in self._flight.blocks:  # still in flight after the last step: due by the end, or late
            self._hand_over(block)
        self._flight.blocks = []
        self.counters.settle_late(self._late, self._late_n)
        self._late, self._late_n = [], 0
        return self.counters


@dataclass(frozen=True)
class BatchLosses:
    """Receptions destroyed, one row each, ordered as the per-packet path reports them: by HELLO, then
    by reason (in ``_RANKED_REASONS``' order: out of range, receiver failed, half-duplex, collision,
    below SINR, channel), then by receiver."""

    hello: IntArray  # index of the HELLO in its batch
    receivers: IntArray
    reason: list[str]  # one LossReason per run of rows (see ``runs``)
    runs: IntArray  # rows in each run of one HELLO and one reason


class LossReason:
    OUT_OF_RANGE = "out_of_range"
    RECEIVER_FAILED = "receiver_failed"
    CHANNEL = "channel"
    JAMMED = "jammed"
    HALF_DUPLEX = "half_duplex"
    COLLISION = "collision"
    BELOW_SINR = "below_sinr"
    DEFERRED = "deferred"  # a whole HELLO, given up by carrier sense (no receiver)


# The order in which the per-packet path reports a HELLO's losses (and the batched path keeps).
_RANKED_REASONS = (LossReason.OUT_OF_RANGE, LossReason.RECEIVER_FAILED, LossReason.HALF_DUPLEX,
                   LossReason.COLLISION, LossReason.BELOW_SINR, LossReason.CHANNEL)
_RANK = {r: k for k, r in enumerate(_RANKED_REASONS)}


@dataclass
class _Heard:
    """Sensed HELLOs (send order): their fields and the receptions left to decide, reception k of HELLO
    ``hello_of[k]`` (local index) at ``receivers[k]``; what the log has been told is lost; who could
    hear each (the interferers' side)."""

    t_s: FloatArray
    senders: IntArray
    rows: FloatArray
    hello_of: IntArray
    receivers: IntArray
    distance_m: FloatArray
    lost: list[tuple[IntArray, IntArray, int]]
    audible: Transmissions

    @staticmethod
    def concat(parts: list[_Heard]) -> _Heard:
        if len(parts) == 1:
            return parts[0]
        offsets = np.cumsum([0] + [p.t_s.shape[0] for p in parts[:-1]])
        return _Heard(np.concatenate([p.t_s for p in parts]), np.concatenate([p.senders for p in parts]),
                      np.concatenate([p.rows for p in parts]),
                      np.concatenate([p.hello_of + o for p, o in zip(parts, offsets, strict=True)]),
                      np.concatenate([p.receivers for p in parts]),
                      np.concatenate([p.distance_m for p in parts]),
                      [(h + o, r, k) for p, o in zip(parts, offsets, strict=True) for h, r, k in p.lost],
                      Transmissions.empty())

    def select(self, keep: BoolArray) -> _Heard:
        """The HELLOs flagged in ``keep``, renumbered, with their receptions and log entries."""
        new_index = np.cumsum(keep) - 1
        rx = keep[self.hello_of]
        lost = [(new_index[h[keep[h]]], r[keep[h]], k) for h, r, k in self.lost]
        return _Heard(self.t_s[keep], self.senders[keep], self.rows[keep], new_index[self.hello_of[rx]],
                      self.receivers[rx], self.distance_m[rx], lost, Transmissions.empty())

    def receptions(self, keep: BoolArray) -> _Heard:
        """The same HELLOs with only the receptions flagged in ``keep``."""
        return _Heard(self.t_s, self.senders, self.rows, self.hello_of[keep], self.receivers[keep],
                      self.distance_m[keep], self.lost, self.audible)


def _batch_losses(lost: list[tuple[IntArray, IntArray, int]]) -> BatchLosses:
    """The destroyed receptions of a batch in the per-packet path's order (HELLO, reason, receiver)."""
    if not lost:
        return BatchLosses(_EMPTY_I, _EMPTY_I, [], _EMPTY_I)
    hello = np.concatenate([h for h, _, _ in lost])
    receivers = np.concatenate([r for _, r, _ in lost])
    rank = np.concatenate([np.full(h.shape[0], k, dtype=np.int64) for h, _, k in lost])
    # Each part is already by HELLO then receiver; a stable sort on (HELLO, reason) keeps that.
    order = np.lexsort((rank, hello))
    hello, receivers, rank = hello[order], receivers[order], rank[order]
    if hello.shape[0] == 0:
        return BatchLosses(_EMPTY_I, _EMPTY_I, [], _EMPTY_I)
    change = np.flatnonzero((hello[1:] != hello[:-1]) | (rank[1:] != rank[:-1])) + 1
    starts = np.concatenate(([0], change))
    runs = np.diff(np.concatenate((starts, [hello.shape[0]])))
    return BatchLosses(hello, receivers, [_RANKED_REASONS[k] for k in rank[starts].tolist()], runs)


class MediumObserver:
    """Hooks the recorder uses to see every transmission and loss; the default does nothing.

    An observer that sets ``batched = True`` also takes a batched medium's decisions with
    :meth:`on_batch` (and lets the run take that path); the per-packet hooks are then not called.
    """

    batched = False

    def on_batch(self, t_s: FloatArray, rows: FloatArray, counts: IntArray, receivers: IntArray,
                 distance_m: FloatArray, latency_s: FloatArray, losses: BatchLosses) -> None:
        """HELLOs decided together, in send order: HELLO k (fields ``rows[k]``, sent at ``t_s[k]``)
        reached the next ``counts[k]`` of ``receivers`` (with their distances and latencies); ``losses``
        are the receptions destroyed, in the order :meth:`on_loss` would have seen them."""
        raise NotImplementedError

    def on_deferred(self, t_s: FloatArray, rows: FloatArray) -> None:
        """HELLOs (fields ``rows``) that carrier sense gave up at ``t_s``: never sent (batched path)."""
        raise NotImplementedError

    def on_transmit(self, t_s: float, hello: Hello, receivers: IntArray, distance_m: FloatArray,
                    latency_s: FloatArray) -> None:
        """``receivers`` are the successful receptions, each arriving at ``t_s + latency_s``."""

    def on_loss(self, t_s: float, hello: Hello, receivers: IntArray, reason: str) -> None:
        """Receptions of ``hello`` destroyed for ``reason``."""


_EMPTY_I = np.zeros(0, dtype=np.int64)
_EMPTY_F = np.zeros(0, dtype=np.float64)
