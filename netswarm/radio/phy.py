"""Airtime, collisions and half-duplex: why a HELLO is lost when nobody drew a number (issue #17).

The protocol model of wireless interference (Gupta and Kumar, 2000): a HELLO occupies the channel for
its airtime T (``radio.phy``: bytes times 8 over the bit rate) from its send time, and reaches a receiver
at the end of it. A reception of HELLO h at robot r fails if

* r is itself transmitting during h's airtime (``half_duplex``: one radio, one direction at a time), or
* another transmission g audible at r (g's sender within Rc of r at g's send time) overlaps h in time
  (``collision``), unless capture is on and h arrives at least ``capture_db`` stronger than every such g
  (received power by log-distance path loss: ``10 n log10(d_g / d_h)`` dB apart).

The SINR model (``radio.phy = "sinr"``) keeps the airtime and half-duplex and replaces the collision rule:
a reception survives when its received power over the noise floor plus the sum of every overlapping
audible transmission's power is at least the threshold (``below_sinr`` otherwise), powers by
log-distance path loss (:class:`LinkBudget`, ns-3's ``LogDistancePropagationLossModel``), less each
link's log-normal shadowing where it is on (:mod:`netswarm.radio.shadowing`).

Two airtimes [t_h, t_h + T) and [t_g, t_g + T) overlap when ``|t_g - t_h| < T``. So a HELLO can be
decided once every transmission up to ``t_h + T`` is known: the batched medium decides the HELLOs whose
airtime has ended by the control step and carries the others to the next step, keeping the recent
transmissions as interferers. These are pure functions on arrays; the medium owns the bookkeeping.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from netswarm.radio.shadowing import Shadowing

__all__ = ["LinkBudget", "Transmissions", "below_sinr", "interference_losses", "overlapping",
           "sinr_losses"]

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


class _Receptions:
    """The receptions being decided (HELLO ``hello[k]`` at robot ``robot[k]``), findable by that pair."""

    def __init__(self, hello: IntArray, robot: IntArray, n_robots: int) -> None:
        self.n = n_robots
        keys = hello * n_robots + robot
        self.size = int(keys.shape[0])
        self._order = np.argsort(keys, kind="stable")
        self._sorted = keys[self._order]

    def find(self, hello: IntArray, robot: IntArray) -> IntArray:
        """Index of each (HELLO, robot) among the receptions (-1: not one of them)."""
        keys = hello * self.n + robot
        at = np.searchsorted(self._sorted, keys)
        ok = at < self.size
        ok[ok] = self._sorted[at[ok]] == keys[ok]
        return np.where(ok, self._order[np.minimum(at, max(self.size - 1, 0))], -1)


def _interferers(tx: Transmissions, h: IntArray, g: IntArray,
                 rx: _Receptions) -> tuple[IntArray, FloatArray, IntArray]:
    """Every reception of an h that an overlapping g was audible at: the reception's index, g's
    sender's distance to its receiver, and g (one entry per such pair)."""
    counts = tx.ptr[g + 1] - tx.ptr[g]
    pos = np.arange(int(counts.sum()), dtype=np.int64) + \
        np.repeat(tx.ptr[g] - (np.cumsum(counts) - counts), counts)
    hit = rx.find(np.repeat(h, counts), tx.audible[pos])
    found = hit >= 0
    return hit[found], tx.distance_m[pos][found], np.repeat(g, counts)[found]


def _half_duplex(tx: Transmissions, h: IntArray, g: IntArray, rx: _Receptions) -> BoolArray:
    """Which receptions are lost because their receiver was itself transmitting (an overlapping g of its
    own), given the overlapping pairs (h, g) of :func:`overlapping`."""
    lost = np.zeros(rx.size, dtype=bool)
    hd = rx.find(h, tx.sender[g])
    lost[hd[hd >= 0]] = True
    return lost


def interference_losses(tx: Transmissions, h: IntArray, g: IntArray, rx_hello: IntArray, rx_robot: IntArray,
                        rx_distance_m: FloatArray, n_robots: int, *, capture_db: float | None,
                        path_loss_exponent: float) -> tuple[BoolArray, BoolArray]:
    """Which receptions (HELLO ``rx_hello[k]`` at robot ``rx_robot[k]``, ``rx_distance_m[k]`` from its
    sender) are lost to half-duplex and which (of the rest) to collisions, given the overlapping pairs
    (h, g) of :func:`overlapping`. Returns two masks over the receptions."""
    rx = _Receptions(rx_hello, rx_robot, n_robots)  # one index for both tests
    half_duplex = _half_duplex(tx, h, g, rx)
    hit, d_interferer, _ = _interferers(tx, h, g, rx)
    if capture_db is not None:
        # Received power falls as d^-n: the wanted HELLO is 10 n log10(d_g / d_h) dB above the other.
        margin = 10.0 * path_loss_exponent * np.log10(np.maximum(d_interferer, 1e-9) /
                                                      np.maximum(rx_distance_m[hit], 1e-9))
        hit = hit[margin < capture_db]
    collided = np.zeros(half_duplex.shape[0], dtype=bool)
    collided[hit] = True
    return half_duplex, collided & ~half_duplex


@dataclass(frozen=True)
class LinkBudget:
    """Log-distance path loss, optional log-normal shadowing and a reception threshold
    (``radio.phy = "sinr"``), in dB and dBm."""

    tx_power_dbm: float
    noise_floor_dbm: float
    sinr_threshold_db: float
    path_loss_exponent: float
    reference_loss_db: float  # at 1 m
    shadowing: Shadowing | None = None

    def received_dbm(self, distance_m: FloatArray, sender: IntArray | None = None,
                     receiver: IntArray | None = None, t_s: FloatArray | None = None) -> FloatArray:
        """``P_tx - L0 - 10 n log10(d / 1 m) - X``; closer than 1 m counts as 1 m (the reference distance).
        X is the shadowing of the link ``sender``-``receiver`` at ``t_s`` (0 without shadowing)."""
        d = np.maximum(np.asarray(distance_m, dtype=float), 1.0)
        loss_db = self.reference_loss_db + 10.0 * self.path_loss_exponent * np.log10(d)
        if self.shadowing is not None:
            if sender is None or receiver is None or t_s is None:
                raise ValueError("received_dbm: shadowing needs the links' sender, receiver and time")
            loss_db = loss_db + self.shadowing.loss_db(sender, receiver, t_s)
        return np.asarray(self.tx_power_dbm - loss_db)


def below_sinr(tx: Transmissions, h: IntArray, g: IntArray, rx_hello: IntArray, rx_robot: IntArray,
               rx_distance_m: FloatArray, n_robots: int, budget: LinkBudget) -> BoolArray:
    """Which receptions fail the SINR test: received power over the noise floor plus the summed power of
    every overlapping transmission audible at the receiver, below the threshold (all in mW)."""
    return _below_sinr(tx, h, g, _Receptions(rx_hello, rx_robot, n_robots), rx_hello, rx_robot,
                       rx_distance_m, budget)


def sinr_losses(tx: Transmissions, h: IntArray, g: IntArray, rx_hello: IntArray, rx_robot: IntArray,
                rx_distance_m: FloatArray, n_robots: int, budget: LinkBudget) -> tuple[BoolArray, BoolArray]:
    """The SINR model's counterpart of :func:`interference_losses`: which receptions are lost to
    half-duplex and which (of the rest) below SINR. Returns two masks over the receptions."""
    rx = _Receptions(rx_hello, rx_robot, n_robots)  # one index for both tests
    half_duplex = _half_duplex(tx, h, g, rx)
    below = _below_sinr(tx, h, g, rx, rx_hello, rx_robot, rx_distance_m, budget)
    return half_duplex, below & ~half_duplex


def _below_sinr(tx: Transmissions, h: IntArray, g: IntArray, rx: _Receptions, rx_hello: IntArray,
                rx_robot: IntArray, rx_distance_m: FloatArray, budget: LinkBudget) -> BoolArray:
    hit, d_interferer, g_of = _interferers(tx, h, g, rx)
    interference_mw = np.zeros(rx_hello.shape[0])
    # Each transmission's shadow is its link's at its own send time.
    p_interferer = budget.received_dbm(d_interferer, tx.sender[g_of], rx_robot[hit], tx.t_s[g_of])
    np.add.at(interference_mw, hit, 10.0 ** (p_interferer / 10.0))
    signal_mw = 10.0 ** (budget.received_dbm(rx_distance_m, tx.sender[rx_hello], rx_robot,
                                             tx.t_s[rx_hello]) / 10.0)
    noise_mw = 10.0 ** (budget.noise_floor_dbm / 10.0)
    sinr_db = 10.0 * np.log10(signal_mw / (noise_mw + interference_mw))
    return np.asarray(sinr_db < budget.sinr_threshold_db)
