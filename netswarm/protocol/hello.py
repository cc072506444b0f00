"""Thread A of Tables II-III: each robot's asynchronous HELLO broadcast, as a SimPy process.

Robots are not synchronised: each starts at a random phase in [0, period) and then broadcasts every
``period_s`` plus a uniform jitter in [-jitter_s, +jitter_s] (real radios jitter their beacons precisely
so that neighbours do not stay in lock-step). The ideal-information channel (``radio.channel = "ideal"``)
instead gives every robot the same fixed phase, just ahead of each control round, and no jitter.
The process only schedules work: ``send(robot, seq)`` hands the HELLO over at its own time, and building
the packet and deciding who hears it belong to the robot and the medium (at once, or batched with the
period's other HELLOs: ``radio.batch``).
"""

from __future__ import annotations

from collections.abc import Callable, Generator
from typing import Any

import numpy as np
import simpy
from simpy.events import NORMAL

__all__ = ["broadcast_hello"]

# Beacons' jitter is drawn this many at a time, to keep generator calls off the per-beacon path. The
# robot's "hello" stream is its own and numpy draws uniforms one after another however many a call asks
# for, so the block size changes no run (tests/test_hello.py). Small, because every robot holds a block
# of Python floats: 256 cost 80 MB at N = 10,000, and their cache misses were part of the 10 % that this
# change and sim.SwarmRun's event-loop changes saved there together.
JITTER_BLOCK = 16


def broadcast_hello(
    env: simpy.Environment,
    robot: int,
    *,
    period_s: float,
    jitter_s: float,
    rng: np.random.Generator,
    send: Callable[[int, int], None],
    is_alive: Callable[[int], bool],
    phase_s: float | None = None,
) -> Generator[simpy.Event, Any, None]:
    """Send HELLO ``seq`` of ``robot`` (``send(robot, seq)``) once a period until the robot fails.

    The first HELLO goes out at ``phase_s`` (default: uniform in [0, period), drawn from ``rng``).
    """
    yield env.timeout(float(rng.uniform(0.0, period_s)) if phase_s is None else phase_s)
    # Draw jitter in blocks: one generator call per JITTER_BLOCK beacons instead of one per beacon.
    block = rng.uniform(-jitter_s, jitter_s, JITTER_BLOCK).tolist() if jitter_s > 0 else [0.0] * JITTER_BLOCK
    # One timer event for the robot's whole life, re-armed every period: what env.timeout(wait) would
    # schedule (the same time, priority and event id, so the same run), without a new Timeout per HELLO
    # (measured on the HELLO path alone, 1,000 processes for 600 s: 1.00 -> 0.82 s of 600,000 HELLOs).
    beacon = simpy.Event(env)
    beacon._ok, beacon._value = True, None
    schedule = env.schedule
    seq = 0
    while is_alive(robot):
        send(robot, seq)
        i = seq % JITTER_BLOCK
        if i == JITTER_BLOCK - 1 and jitter_s > 0:
            nxt = rng.uniform(-jitter_s, jitter_s, JITTER_BLOCK).tolist()
            wait = period_s + block[i]
            block = nxt
        else:
            wait = period_s + block[i]
        seq += 1
        beacon.callbacks = []
        schedule(beacon, NORMAL, wait)
        yield beacon
