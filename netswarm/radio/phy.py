"""Airtime, collisions and half-duplex: why a HELLO is lost when nobody drew a number (issue #17).

The protocol model of wireless interference (Gupta and Kumar, 2000): a HELLO occupies the channel for
its airtime T (``radio.phy``: bytes times 8 over the bit rate) from its send time, and reaches a receiver
at the end of it. A reception of HELLO h at robot r fails if

* r is itself transmitting during h's airtime (``half_duplex``: one radio, one direction at a time), or
* another transmission g audible at r (g's sender within Rc of r at g's send time) overlaps h in time
  (``collision``), unless capture is on and h arrives at least ``capture_db`` stronger than every such g
  (received power by log-distance path loss: ``10 n log10(d_g / d_h)`` dB apart).

Two airtimes [t_h, t_h + T) and [t_g, t_g + T) overlap when ``|t_g - t_h| < T``. So a HELLO can be
decided once every transmission up to ``t_h + T`` is known: the batched medium decides the HELLOs whose
airtime has ended by the control step and carries the others to the next step, keeping the recent
transmissions as interferers. These are pure functions on arrays; the medium owns the bookkeeping.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = ["Transmissions", "interference_losses", "overlapping"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


@dataclass(frozen=True)
class Transmissions:
    """Transmissions in send order, each with who could hear it: transmission k, from ``sender[k]`` at
    ``t_s[k]``, was audible at ``audible[ptr[k]:ptr[k+1]]`` (every robot within range then, failed ones
    included) at distances ``distance_m[ptr[k]:ptr[k+1]]``."""

    t_s: FloatArray
    sender: IntArray
    ptr: IntArray
    audible: IntArray
    distance_m: FloatArray

    @property
    def size(self) -> int:
        return int(self.t_s.shape[0])

    @staticmethod
    def empty() -> Transmissions:
        z = np.zeros(0, dtype=np.int64)
        return Transmissions(np.zeros(0), z, np.zeros(1, dtype=np.int64), z, np.zeros(0))

    def select(self, keep: BoolArray) -> Transmissions:
        counts = np.diff(self.ptr)
        rows = np.repeat(keep, counts)
        ptr = np.concatenate(([0], np.cumsum(counts[keep]))).astype(np.int64)
        return Transmissions(self.t_s[keep], self.sender[keep], ptr, self.audible[rows],
                             self.distance_m[rows])

    def append(self, other: Transmissions) -> Transmissions:
        if other.size == 0:
            return self
        if self.size == 0:
            return other
        return Transmissions(np.concatenate((self.t_s, other.t_s)),
                             np.concatenate((self.sender, other.sender)),
                             np.concatenate((self.ptr, other.ptr[1:] + self.ptr[-1])),
                             np.concatenate((self.audible, other.audible)),
                             np.concatenate((self.distance_m, other.distance_m)))


def overlapping(t_s: FloatArray, which: IntArray, airtime_s: float) -> tuple[IntArray, IntArray]:
    """Every pair (h, g) of transmissions whose airtimes overlap, h from ``which`` (indices into the
    sorted send times ``t_s``) and g any other: ``|t_g - t_h| < airtime_s``. Returns (h, g) index arrays,
    by h then g."""
    lo = np.searchsorted(t_s, t_s[which] - airtime_s, side="right")
    hi = np.searchsorted(t_s, t_s[which] + airtime_s, side="left")
    n = hi - lo
    h = np.repeat(which, n)
    g = np.arange(int(n.sum()), dtype=np.int64) + np.repeat(lo - (np.cumsum(n) - n), n)
    other = g != h
    return h[other], g[other]


def interference_losses(tx: Transmissions, h: IntArray, g: IntArray, rx_hello: IntArray, rx_robot: IntArray,
                        rx_distance_m: FloatArray, n_robots: int, *, capture_db: float | None,
                        path_loss_exponent: float) -> tuple[BoolArray, BoolArray]:
    """Which receptions (HELLO ``rx_hello[k]`` at robot ``rx_robot[k]``, ``rx_distance_m[k]`` from its
    sender) are lost to half-duplex and which (of the rest) to collisions, given the overlapping pairs
    (h, g) of :func:`overlapping`. Returns two masks over the receptions."""
    rx_key = rx_hello * n_robots + rx_robot
    order = np.argsort(rx_key, kind="stable")
    sorted_keys = rx_key[order]

    def lookup(keys: IntArray) -> IntArray:
        """Position of each key among the receptions (-1: not a reception)."""
        at = np.searchsorted(sorted_keys, keys)
        ok = at < sorted_keys.shape[0]
        ok[ok] = sorted_keys[at[ok]] == keys[ok]
        return np.where(ok, order[np.minimum(at, max(sorted_keys.shape[0] - 1, 0))], -1)

    half_duplex = np.zeros(rx_key.shape[0], dtype=bool)
    hd = lookup(h * n_robots + tx.sender[g])
    half_duplex[hd[hd >= 0]] = True
    # Every robot that could hear g, as a would-be reception of h: the collisions at it.
    counts = tx.ptr[g + 1] - tx.ptr[g]
    pos = np.arange(int(counts.sum()), dtype=np.int64) + \
        np.repeat(tx.ptr[g] - (np.cumsum(counts) - counts), counts)
    hit = lookup(np.repeat(h, counts) * n_robots + tx.audible[pos])
    found = hit >= 0
    hit, d_interferer = hit[found], tx.distance_m[pos][found]
    if capture_db is not None:
        # Received power falls as d^-n: the wanted HELLO is 10 n log10(d_g / d_h) dB above the other.
        margin = 10.0 * path_loss_exponent * np.log10(np.maximum(d_interferer, 1e-9) /
                                                      np.maximum(rx_distance_m[hit], 1e-9))
        hit = hit[margin < capture_db]
    collided = np.zeros(rx_key.shape[0], dtype=bool)
    collided[hit] = True
    return half_duplex, collided & ~half_duplex
