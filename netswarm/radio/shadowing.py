"""Log-normal shadowing: why two links of the same length are not equally good (issue #17).

Log-distance path loss (:class:`netswarm.radio.phy.LinkBudget`) gives every link of length d the same
received power. Obstacles, terrain and antenna orientation make real links differ by a slowly changing
amount: in dB, a Gaussian term X_ij(t) ~ N(0, sigma^2) added to the path loss (log-normal shadowing,
Rappaport, *Wireless Communications*, sec. 4.9.2; ns-3's ``RandomPropagationLossModel`` draws it afresh
per packet, which makes it fast fading instead). Here X is

* **reciprocal and per link**: X_ij = X_ji, one process per unordered pair of robots;
* **correlated in time** (``shadowing_coherence_s`` = tau): X is drawn independently at the instants
  k * tau and interpolated between them, rescaled so that every instant keeps the variance sigma^2:
  ``X(t) = sigma * ((1 - f) Z_k + f Z_(k+1)) / sqrt((1 - f)^2 + f^2)`` with k = floor(t / tau), f the
  fraction. Two instants tau apart or more share at most one draw; 2 tau apart or more, none. Without
  tau, each link keeps one draw for the whole run (a static environment);
* **stateless**: Z_k of link (i, j) is a counter-based draw, a hash of the run's ``radio.shadowing``
  stream key, i, j and k (SplitMix64, Steele et al. 2014), made normal by Box-Muller. So the value a
  reception sees does not depend on the order in which the medium decides receptions, or on which
  receptions it decides at all: the batched and per-packet paths, a logged and an unlogged run, see the
  same shadows.

The medium still hears nothing beyond ``radio.range_m`` (ns-3 users chain ``RangePropagationLossModel``
after the log-distance model for the same cut-off): a link shadowed up can reach at most Rc.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["Shadowing", "standard_normal_at"]

FloatArray = NDArray[np.float64]

_U64 = np.uint64
_GOLDEN = _U64(0x9E3779B97F4A7C15)


def _mix(z: NDArray[np.uint64]) -> NDArray[np.uint64]:
    """SplitMix64's finaliser: a bijection of 64-bit words whose every output bit depends on every input
    bit (uint64 arithmetic wraps, as the algorithm needs)."""
    z = (z ^ (z >> _U64(30))) * _U64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> _U64(27))) * _U64(0x94D049BB133111EB)
    return z ^ (z >> _U64(31))


def _words(a: ArrayLike) -> NDArray[np.uint64]:
    return np.atleast_1d(np.asarray(a, dtype=np.int64)).astype(np.uint64)


def standard_normal_at(key: int, i: ArrayLike, j: ArrayLike, k: ArrayLike) -> FloatArray:
    """One N(0, 1) value per (i, j, k), a pure function of them and ``key`` (elementwise, broadcast)."""
    h = np.full(1, key, dtype=np.uint64)
    for w in (_words(i), _words(j), _words(k)):
        h = _mix(h ^ (w * _GOLDEN + _GOLDEN))
    h2 = _mix(h + _GOLDEN)
    # 53 random bits each: u1 in (0, 1] keeps the logarithm finite.
    u1 = ((h >> _U64(11)).astype(np.float64) + 1.0) / 2.0 ** 53
    u2 = (h2 >> _U64(11)).astype(np.float64) / 2.0 ** 53
    return np.asarray(np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2))


@dataclass(frozen=True)
class Shadowing:
    """Per-link log-normal shadowing of ``sigma_db``, constant (``coherence_s`` None) or changing over
    ``coherence_s``; ``key`` comes from the run's ``radio.shadowing`` stream."""

    sigma_db: float
    coherence_s: float | None
    key: int

    @staticmethod
    def from_seed_sequence(sigma_db: float, coherence_s: float | None,
                           seq: np.random.SeedSequence) -> Shadowing:
        return Shadowing(sigma_db, coherence_s, int(seq.generate_state(1, dtype=np.uint64)[0]))

    def loss_db(self, a: ArrayLike, b: ArrayLike, t_s: ArrayLike) -> FloatArray:
        """X in dB for the link between robots ``a[k]`` and ``b[k]`` at ``t_s[k]`` (added to the path loss:
        positive is weaker)."""
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        if self.coherence_s is None:
            return self.sigma_db * standard_normal_at(self.key, lo, hi, 0)
        x = np.asarray(t_s, dtype=np.float64) / self.coherence_s
        k = np.floor(x)
        f = x - k
        z0 = standard_normal_at(self.key, lo, hi, k)
        z1 = standard_normal_at(self.key, lo, hi, k + 1.0)
        return np.asarray(self.sigma_db * ((1.0 - f) * z0 + f * z1) / np.sqrt((1.0 - f) ** 2 + f ** 2))
