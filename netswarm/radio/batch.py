"""A control period's HELLOs decided together: the same receptions as one by one, at a fraction of the cost.

Every HELLO is still sent at its own time by its own robot's process (``protocol.hello``, Tables II-III's
Thread A); what is batched is the *work* of deciding who hears it (issue #16). Nothing a HELLO's fate
depends on changes inside a control period: the senders' advertised state, every robot's held velocity
(so the pair distances ``a + 2 b tau + c tau^2`` of ``radio.pairs``), who is alive (a failure makes the
medium catch up first), and the loss models' and latency model's draws, which are taken in send order,
receiver by receiver, exactly as the per-packet path takes them. So the medium queues each HELLO as it is
sent (time, sender, sequence number) and decides the queue, in numpy, when anything next needs to know:
at the control step, at a failure, or when the Python API reads the counters.

Arrivals keep their own times. A reception whose latency carries it past the moment of deciding stays in
flight and is handed over later, under SimPy's rule for events at the same instant: a reception due
exactly at a control step is seen by that step only if its HELLO was sent before the previous step (its
arrival event would have been created first), or with zero latency (handed over as it was sent).

``Medium(exact=True)``, the per-packet reference, and the per-packet path a log or jamming needs, stay; a
property test holds this path equal to the reference, reception for reception.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from netswarm.compiled import Twin

__all__ = ["Arrivals", "HelloQueue", "InFlight", "add_latencies", "add_latencies_numpy",
           "candidate_distances", "candidate_distances_numpy", "expand_candidates", "split_due"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


class HelloQueue:
    """HELLOs sent since the medium last caught up, in the order their processes sent them."""

    def __init__(self) -> None:
        self.t_s: list[float] = []
        self.sender: list[int] = []
        self.seq: list[int] = []

    def __len__(self) -> int:
        return len(self.sender)

    def take(self) -> tuple[FloatArray, IntArray, IntArray]:
        """Send times, senders and sequence numbers of the queued HELLOs; the queue is left empty."""
        out = (np.array(self.t_s, dtype=np.float64), np.array(self.sender, dtype=np.int64),
               np.array(self.seq, dtype=np.int64))
        self.t_s, self.sender, self.seq = [], [], []
        return out


def expand_candidates(indptr: IntArray, senders: IntArray) -> tuple[IntArray, IntArray]:
    """For HELLOs from ``senders``, every (HELLO, candidate pair) in order: HELLO by HELLO, each sender's
    candidates in the pair set's order (by receiver id). Returns the HELLO of each and the pair's index
    into the CSR arrays whose row pointers are ``indptr``."""
    start = indptr[senders]
    count = indptr[senders + 1] - start
    hello_of = np.repeat(np.arange(senders.shape[0], dtype=np.int64), count)
    # Pair index = the sender's first pair + the position within its run of candidates.
    first_of_run = np.cumsum(count) - count
    pair = np.arange(hello_of.shape[0], dtype=np.int64) + np.repeat(start - first_of_run, count)
    return hello_of, pair


def candidate_distances_numpy(indptr: IntArray, senders: IntArray, t_s: FloatArray, t0_s: float,
                              a: FloatArray, b2: FloatArray, c: FloatArray,
                              dst: IntArray) -> tuple[IntArray, IntArray, FloatArray]:
    """Every (HELLO, candidate receiver) of :func:`expand_candidates`, with the squared distance at the
    HELLO's send time ``a + tau (b2 + tau c)``, tau = ``t_s`` - ``t0_s`` (``radio.pairs``; b2 = 2 b).
    Returns (HELLO, receiver, squared distance) per candidate."""
    hello_of, pair = expand_candidates(indptr, senders)
    tau = (t_s - t0_s).take(hello_of)
    return hello_of, dst.take(pair), a.take(pair) + tau * (b2.take(pair) + tau * c.take(pair))


_candidate_distances = Twin("candidate_distances")


def candidate_distances(indptr: IntArray, senders: IntArray, t_s: FloatArray, t0_s: float,
                        a: FloatArray, b2: FloatArray, c: FloatArray,
                        dst: IntArray) -> tuple[IntArray, IntArray, FloatArray]:
    """:func:`candidate_distances_numpy` (or its compiled twin, netswarm.compiled)."""
    if not Twin.use():
        return candidate_distances_numpy(indptr, senders, t_s, t0_s, a, b2, c, dst)
    return _candidate_distances(indptr, senders, t_s, t0_s, a, b2, c, dst)


def add_latencies_numpy(total_s: float, latency_s: float, counts: IntArray) -> float:
    """``total_s`` plus ``latency_s`` times each broadcast's reception count, added one broadcast after
    another in send order (the per-packet path's own sum, so the counters agree to the last bit)."""
    for x in (latency_s * counts).tolist():
        total_s += x
    return total_s


_add_latencies = Twin("add_latencies")


def add_latencies(total_s: float, latency_s: float, counts: IntArray) -> float:
    """:func:`add_latencies_numpy` (or its compiled twin)."""
    if not Twin.use():
        return add_latencies_numpy(total_s, latency_s, counts)
    return _add_latencies(total_s, latency_s, counts)


@dataclass(frozen=True)
class Arrivals:
    """Receptions of decided HELLOs, grouped by HELLO (the tables' ``receive_rows`` layout): HELLO k,
    whose fields are ``rows[k]``, reaches the next ``counts[k]`` of ``receivers`` at ``arrival_s[k]``
    after a latency of ``delay_s[k]``; ``period`` is the control period it was sent in."""

    arrival_s: FloatArray
    delay_s: FloatArray
    rows: FloatArray
    counts: IntArray
    receivers: IntArray
    period: int

    def select(self, mask: BoolArray) -> Arrivals:
        """The HELLOs flagged in ``mask``, with their receivers."""
        return Arrivals(self.arrival_s[mask], self.delay_s[mask], self.rows[mask], self.counts[mask],
                        self.receivers[np.repeat(mask, self.counts)], self.period)

    @property
    def size(self) -> int:
        return int(self.receivers.shape[0])


def split_due(block: Arrivals, now_s: float, period: int) -> tuple[Arrivals | None, Arrivals | None]:
    """The part of ``block`` due by ``now_s`` and the part still in flight (None where empty).

    Due: arrived before now, or exactly now with zero latency (handed over as it was sent) or sent before
    the control step that scheduled the current period's end (``block.period < period``): SimPy runs
    events at the same instant in the order they were created.
    """
    arr = block.arrival_s
    tie_ok = block.period < period
    due = (arr < now_s) | ((arr == now_s) & (tie_ok | (block.delay_s == 0.0)))
    if due.all():
        return block, None
    if not due.any():
        return None, block
    return block.select(due), block.select(~due)


class InFlight:
    """Receptions decided but not yet arrived, oldest first."""

    def __init__(self) -> None:
        self.blocks: list[Arrivals] = []

    def __bool__(self) -> bool:
        return bool(self.blocks)

    def add(self, block: Arrivals) -> None:
        if block.size:
            self.blocks.append(block)

    def pop_due(self, now_s: float, period: int) -> list[Arrivals]:
        """Take out every reception due by ``now_s`` (see :func:`split_due`), in the order decided."""
        due: list[Arrivals] = []
        keep: list[Arrivals] = []
        for block in self.blocks:
            d, k = split_due(block, now_s, period)
            if d is not None:
                due.append(d)
            if k is not None:
                keep.append(k)
        self.blocks = keep
        return due
