"""Fault injection: GPS errors, robot failures and drifting HELLO clocks (paper §IV-D; issue #6).

* **GPS error** (Fig. 11): "we add a random error from 0 to 5 m to each robot's position information in
  every iteration" — every control step each robot's believed position is its true one plus an offset
  of uniform magnitude in [0, max_m] and uniform direction (in the plane for 2-D swarms), or a Gaussian
  offset. Only believed positions carry it: the controller and the HELLOs see it, the medium does not.
* **Robot failure** (Fig. 12): "a failed robot cannot communicate with its neighbors nor move any
  further". At its failure time (on the travel clock) a robot stops where it is, sends nothing more and
  hears nothing more; its neighbours learn of it only as its table entries expire.
* **Clock drift**: each robot's HELLO period is scaled by a fixed (1 + d), d uniform in +-drift ppm,
  on top of the per-beacon jitter of ``radio.hello_jitter_s``.

Loss bursts in time (``radio.loss.WindowedLossModel``) and jammed regions (``radio.jamming``) are the
radio's share of the faults. The maths here is pure numpy; :func:`fail_robots` is the SimPy process that
applies a failure schedule.
"""

from __future__ import annotations

from collections.abc import Callable, Generator, Sequence
from typing import Any

import numpy as np
import simpy
from numpy.typing import NDArray

from netswarm.config import FailureConfig, GaussianGpsError, GpsErrorConfig, UniformGpsError

__all__ = ["clock_periods", "fail_robots", "gps_offsets"]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


def gps_offsets(cfg: GpsErrorConfig, n: int, dims: int, rng: np.random.Generator) -> FloatArray | None:
    """This iteration's GPS error for each of ``n`` robots, or None when the scenario has none."""
    if isinstance(cfg, UniformGpsError):
        direction = rng.normal(size=(n, 3))
        if dims == 2:
            direction[:, 2] = 0.0
        norm = np.sqrt(np.einsum("ij,ij->i", direction, direction))
        direction /= np.where(norm > 0.0, norm, 1.0)[:, None]
        return direction * rng.uniform(0.0, cfg.max_m, n)[:, None]
    if isinstance(cfg, GaussianGpsError):
        err = rng.normal(0.0, cfg.sigma_m, size=(n, 3))
        if dims == 2:
            err[:, 2] = 0.0
        return err
    return None


def clock_periods(period_s: float, n: int, drift_ppm: float, rng: np.random.Generator) -> list[float]:
    """Each robot's HELLO period under a fixed clock drift, uniform in +-``drift_ppm`` parts per million."""
    if drift_ppm == 0.0:
        return [period_s] * n
    return (period_s * (1.0 + 1e-6 * rng.uniform(-drift_ppm, drift_ppm, n))).tolist()


def fail_robots(
    env: simpy.Environment,
    failures: Sequence[FailureConfig],
    *,
    travel_started: simpy.Event,
    candidates: Callable[[], IntArray],
    fail: Callable[[int], None],
    rng: np.random.Generator,
) -> Generator[simpy.Event, Any, None]:
    """Apply ``failures`` at their travel-clock times; random ``count``s are drawn from ``candidates()``
    (the live robots that may fail) at the moment of failure, in id order, so the draw is reproducible."""
    start_s = yield travel_started
    for failure in sorted(failures, key=lambda f: f.at_s):
        due = start_s + failure.at_s
        if due > env.now:
            yield env.timeout(due - env.now)
        if failure.robots:
            victims = list(failure.robots)
        else:
            pool = candidates()
            k = min(failure.count, int(pool.shape[0]))
            victims = sorted(rng.choice(pool, size=k, replace=False).tolist())
        for robot in victims:
            fail(int(robot))
