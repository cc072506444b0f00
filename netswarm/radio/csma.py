"""Carrier sense before sending: unslotted non-persistent CSMA (issue #17; Kleinrock and Tobagi, 1975).

A robot about to send a HELLO listens first. If it hears the channel busy (a transmission it can hear
began at least ``sense_delay_s`` ago and has not ended ``sense_delay_s`` ago: propagation and detection
take that long), it does not wait for the end but tries again after a random back-off (exponential with
mean ``backoff_mean_s``), and gives the HELLO up after ``max_attempts`` busy attempts (``deferred``).
Otherwise it sends at once. Two robots that start within ``sense_delay_s`` of each other cannot hear each
other in time: that is where CSMA's collisions come from.

The HELLO is built when the robot decides to send it (its fields are of that instant) and goes on the
air at the attempt that finds the channel idle. Attempts are decided in time order, one after another
(each depends on the transmissions before it), inside the medium's batched catch-up; attempts not yet due
carry over to the next control step. Whether robot s hears a transmission of robot g is decided by the
medium's pair distances at g's send time (``hears``).
"""

from __future__ import annotations

import heapq
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["CarrierSense", "Sent"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@dataclass(frozen=True)
class Sent:
    """HELLOs that went on the air, in send order (their rows are the fields built at posting), and the
    HELLOs given up (``given_up_t_s``: the time of the last busy attempt; ``given_up_rows``)."""

    t_s: FloatArray
    senders: IntArray
    rows: FloatArray
    given_up_t_s: FloatArray
    given_up_rows: FloatArray


class CarrierSense:
    """The attempts still to make and the recent transmissions each attempt listens for."""

    def __init__(self, *, airtime_s: float, sense_delay_s: float, backoff_mean_s: float, max_attempts: int,
                 rng: np.random.Generator) -> None:
        self.airtime_s = airtime_s
        self.sense_delay_s = sense_delay_s
        self.backoff_mean_s = backoff_mean_s
        self.max_attempts = max_attempts
        self._rng = rng
        # (attempt time, HELLO number, attempt): the number, unique and in offer order, breaks time ties.
        self._heap: list[tuple[float, int, int]] = []
        self._rows: dict[int, tuple[int, NDArray[np.float64]]] = {}  # HELLO number -> (sender, fields)
        self._next = 0
        self._recent: deque[tuple[float, int]] = deque()  # (start time, sender) of recent transmissions
        self.attempts = 0  # every attempt, busy or not (the offered load G of Kleinrock and Tobagi)

    def offer(self, t_s: FloatArray, senders: IntArray, rows: FloatArray) -> None:
        """HELLOs the robots decided to send at ``t_s`` (first attempts then)."""
        for t, s, row in zip(t_s.tolist(), senders.tolist(), rows, strict=True):
            k = self._next
            self._next += 1
            self._rows[k] = (s, row)
            heapq.heappush(self._heap, (t, k, 1))

    def send_due(self, before_s: float, hears: Callable[[int, int, float], bool]) -> Sent:
        """Make every attempt due before ``before_s``, in time order; the HELLOs that went on the air.

        ``hears(s, g, t_g)``: whether robot s hears robot g's transmission that began at ``t_g``."""
        heap, recent = self._heap, self._recent
        t_out: list[float] = []
        s_out: list[int] = []
        r_out: list[NDArray[np.float64]] = []
        t_gone: list[float] = []
        r_gone: list[NDArray[np.float64]] = []
        busy_from, busy_for = self.sense_delay_s, self.airtime_s
        while heap and heap[0][0] < before_s:
            t, k, attempt = heapq.heappop(heap)
            self.attempts += 1
            # Transmissions that ended (as heard) before t can be forgotten: attempts come in time order.
            while recent and recent[0][0] + busy_from + busy_for <= t:
                recent.popleft()
            sender, row = self._rows[k]
            # A robot knows when it is transmitting itself; others' transmissions it hears after a delay.
            busy = any(g == sender or (t_g + busy_from <= t and hears(sender, g, t_g)) for t_g, g in recent)
            if not busy:
                recent.append((t, sender))
                t_out.append(t)
                s_out.append(sender)
                r_out.append(row)
                del self._rows[k]
            elif attempt >= self.max_attempts:
                t_gone.append(t)
                r_gone.append(row)
                del self._rows[k]
            else:
                heapq.heappush(heap, (t + float(self._rng.exponential(self.backoff_mean_s)), k, attempt + 1))
        width = (r_out or r_gone)[0].shape[0] if (r_out or r_gone) else 0
        return Sent(np.array(t_out, dtype=np.float64), np.array(s_out, dtype=np.int64),
                    np.array(r_out) if r_out else np.zeros((0, width)),
                    np.array(t_gone, dtype=np.float64), np.array(r_gone) if r_gone else np.zeros((0, width)))

    @property
    def pending(self) -> int:
        return len(self._heap)
