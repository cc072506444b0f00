"""The self-adaptive mechanism of Table II: each robot tunes alpha_A/alpha_R and beta_G/beta_T.

From a robot's own table it computes Avr(i), the mean, and SD(i), the standard deviation of its
neighbour distances, then (reading of the garbled printed table, see docs/paper-notes.md):

* Avr(i) - Rd > Th1                      -> alpha_A/alpha_R += Delta1   (neighbours too far)
* Rd - Avr(i) > Th2                      -> alpha_A/alpha_R -= Delta1   (neighbours too close)
* SD(i) <= Th3 and |Avr(i) - Rd| <= Th4 -> beta_G/beta_T   += Delta2   (stable, at the desired distance;
  ``stable_rule = "range"``: Rc - Avr(i) > Th4 instead)
* SD(i) > Th5                            -> beta_G/beta_T   -= Delta2   (topology distorted)

Ratios are clamped to [ratio_min, ratio_max]; weights follow from alpha_A + alpha_R = 1 and
beta_G + beta_T = 1, so w_first = r / (1 + r). A robot with no neighbours keeps its ratios.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from netswarm.config import AdaptiveConfig, StableRule

__all__ = ["neighbour_distance_stats", "update_ratios", "weights_from_ratio"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


def neighbour_distance_stats(owner: IntArray, distance_m: FloatArray,
                             n_robots: int) -> tuple[FloatArray, FloatArray, IntArray]:
    """Avr(i), SD(i) and neighbour count per robot (NaN where undefined)."""
    count = np.bincount(owner, minlength=n_robots)
    s1 = np.bincount(owner, weights=distance_m, minlength=n_robots)
    s2 = np.bincount(owner, weights=distance_m * distance_m, minlength=n_robots)
    # Divisions guarded by ``where`` (cheaper than an errstate context on this hot path).
    mean = np.divide(s1, count, out=np.full(n_robots, np.nan), where=count > 0)
    # Sample standard deviation: undefined (NaN) for a single neighbour, so one link alone never
    # counts as "a stable topology".
    var = np.divide(np.maximum(s2 - count * mean * mean, 0.0), count - 1, out=np.full(n_robots, np.nan),
                    where=count > 1)
    return mean, np.sqrt(var), count


def update_ratios(avr: FloatArray, sd: FloatArray, alpha_ratio: FloatArray, beta_ratio: FloatArray,
                  cfg: AdaptiveConfig, desired_m: float,
                  range_m: float) -> tuple[FloatArray, FloatArray]:
    """One round of Table II's adjustments; returns new (alpha_ratio, beta_ratio)."""
    has = ~np.isnan(avr)
    dev = np.where(has, avr - desired_m, 0.0)
    has_sd = has & ~np.isnan(sd)
    sdv = np.where(has_sd, sd, 0.0)
    a = alpha_ratio + cfg.delta1 * ((has & (dev > cfg.th1_m)).astype(float)
                                    - (has & (-dev > cfg.th2_m)).astype(float))
    if cfg.stable_rule is StableRule.DESIRED:
        held = np.abs(dev) <= cfg.th4_m
    else:
        held = range_m - np.where(has, avr, range_m) > cfg.th4_m
    stable = has_sd & (sdv <= cfg.th3_m) & held
    distorted = has_sd & (sdv > cfg.th5_m)
    b = beta_ratio + cfg.delta2 * (stable.astype(float) - distorted.astype(float))
    # minimum/maximum rather than np.clip: the same values, without np.clip's per-call overhead.
    lo, hi = cfg.ratio_min, cfg.ratio_max
    return np.minimum(np.maximum(a, lo), hi), np.minimum(np.maximum(b, lo), hi)


def weights_from_ratio(ratio: FloatArray) -> tuple[FloatArray, FloatArray]:
    """(w1, w2) with w1 / w2 = ratio and w1 + w2 = 1."""
    w1 = ratio / (1.0 + ratio)
    return w1, 1.0 - w1
