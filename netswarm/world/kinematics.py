"""The integrator process: one fixed-period, vectorised step for all robots, separate from the network.

The process only keeps time; ``step`` (wired by ``netswarm.sim``) advances the true positions, lets every
controller read its table and choose a velocity, and refreshes the medium's spatial index. Running it at
a fixed period is the paper's "collective motion is carried out in multiple rounds".
"""

from __future__ import annotations

from collections.abc import Callable, Generator
from typing import Any

import simpy

__all__ = ["integrate_motion"]


def integrate_motion(env: simpy.Environment, period_s: float,
                     step: Callable[[float], bool]) -> Generator[simpy.Event, Any, None]:
    """Call ``step(now)`` every ``period_s`` until it returns False."""
    k = 0
    while step(env.now):
        k += 1
        # Multiply rather than accumulate, so step times carry no rounding drift.
        yield env.timeout(k * period_s - env.now)
