"""What a run will cost, estimated before it starts, and the refusal of what this machine cannot run.

``netswarm check``, ``netswarm run`` and ``netswarm sweep`` (every point) call :func:`check_runnable`
after the scenario has validated: a scenario can be valid and still not fit (``n_robots = 1e9``,
``length_m = 1e15``, ``waypoint_spacing_m = 1e-6``). The estimate is deliberately simple — a sum of the
terms that grow — with constants measured on this project's machine (peak RSS and SimPy events of runs
at N = 10 to 3000, dense deployments and 1 m waypoint spacings), rounded up:

* memory: the interpreter and libraries (~100 MiB), ~25 KiB per robot, ~600 B per pair of robots within
  Rc at deployment (the k-d tree and the networkx biconnectivity check), ~100 B per waypoint, and
  ~120 B per robot and waypoint (the progress-along-P projection, every robot onto every segment);
* work: SimPy events — each robot's HELLOs over ``run.max_time_s`` (one per control period on the ideal
  channel), each with its delivery events (none at zero latency, one per broadcast at a constant
  latency, one per receiver otherwise), plus the control steps — and, with a leader, the per-step
  progress projection counted as 1/100 event per robot and waypoint.

A run whose memory estimate exceeds 80 % of this machine's RAM, or whose work exceeds 10^10 events
(about two days at 50,000 events/s), is refused with one line naming the field that dominates and the
environment variable that lifts the limit on a bigger machine: ``NETSWARM_MAX_MEMORY_MIB`` and
``NETSWARM_MAX_EVENTS``.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from netswarm.config import Channel, ConstantLatency, PathKind, Scenario, ScenarioError, Strategy

__all__ = ["DEFAULT_MAX_EVENTS", "Estimate", "check_runnable", "estimate", "limits"]

MIB = 1024.0 * 1024.0
_BASE_BYTES = 100.0 * MIB
_ROBOT_BYTES = 25.0 * 1024.0
_PAIR_BYTES = 600.0
_WAYPOINT_BYTES = 100.0
_PROJECTION_BYTES = 120.0  # per robot and waypoint
_PROJECTION_EVENTS = 0.01  # per robot and waypoint, per control step (leader runs)

DEFAULT_MAX_EVENTS = 1e10
_MEMORY_SHARE = 0.8
_EVENTS_PER_S = 50_000.0


@dataclass(frozen=True)
class Estimate:
    """A run's estimated peak memory and work, with the term that dominates each (a scenario field)."""

    memory_bytes: float
    memory_field: str
    events: float
    events_field: str


def _waypoints(sc: Scenario) -> float:
    p = sc.path
    if p.kind is PathKind.POLYLINE:
        length = sum(math.dist(a, b) for a, b in zip(p.waypoints, p.waypoints[1:], strict=False))
    else:
        length = p.length_m
    return length / p.waypoint_spacing_m + 2.0


def _path_field(sc: Scenario) -> str:
    """The field to blame for too many waypoints: the spacing if it is below its default, else the length."""
    if sc.path.waypoint_spacing_m < type(sc.path).model_fields["waypoint_spacing_m"].default:
        return "path.waypoint_spacing_m"
    return "path.waypoints" if sc.path.kind is PathKind.POLYLINE else "path.length_m"


def _neighbours(sc: Scenario) -> float:
    """Robots within Rc of a robot at deployment, at the deployment's mean spacing."""
    n = sc.swarm.n_robots
    ratio = sc.radio.range_m / sc.deployment_spacing_m()
    k = math.pi * ratio**2 if sc.swarm.dimensions == 2 else 4.0 / 3.0 * math.pi * ratio**3
    return min(float(n - 1), k)


def estimate(sc: Scenario) -> Estimate:
    """The estimate :func:`check_runnable` judges (see the module docstring for its terms)."""
    n = float(sc.swarm.n_robots)
    k = _neighbours(sc)
    wp = _waypoints(sc)
    memory = {
        "swarm.n_robots": n * _ROBOT_BYTES,
        "swarm.deploy_spacing_m": n * k * _PAIR_BYTES,
        _path_field(sc): wp * _WAYPOINT_BYTES + n * wp * _PROJECTION_BYTES,
    }
    steps = sc.run.max_time_s / sc.motion.control_period_s
    ideal = sc.radio.channel is Channel.IDEAL
    hello_period = sc.motion.control_period_s if ideal else sc.radio.hello_period_s
    lat = sc.radio.latency
    if ideal or (isinstance(lat, ConstantLatency) and lat.delay_s == 0.0):
        per_hello = 1.0
    elif isinstance(lat, ConstantLatency):
        per_hello = 2.0
    else:
        per_hello = 1.0 + k
    events = {
        "run.max_time_s": steps + n * (sc.run.max_time_s / hello_period) * per_hello,
        _path_field(sc): (steps * n * wp * _PROJECTION_EVENTS
                                    if sc.leader.strategy is not Strategy.LEADERLESS else 0.0),
    }
    mem_field = max(memory, key=lambda f: memory[f])
    ev_field = max(events, key=lambda f: events[f])
    return Estimate(_BASE_BYTES + sum(memory.values()), mem_field, sum(events.values()), ev_field)


def _physical_memory_bytes() -> float:
    try:
        return float(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):  # not a POSIX system: assume a small machine
        return 4.0 * 1024.0 * MIB


def _env_limit(name: str) -> float | None:
    raw = os.environ.get(name)
    if raw is None or raw.strip() == "":
        return None
    try:
        value = float(raw)
    except ValueError:
        value = math.nan
    if not math.isfinite(value) or value <= 0.0:
        raise ScenarioError(f"{name}: must be a positive number, got {raw!r}")
    return value


def limits() -> tuple[float, float, str]:
    """(memory in bytes, events, where the memory limit comes from): this machine's, or those the
    environment variables set."""
    mem_mib = _env_limit("NETSWARM_MAX_MEMORY_MIB")
    max_events = _env_limit("NETSWARM_MAX_EVENTS")
    if mem_mib is not None:
        memory, source = mem_mib * MIB, "NETSWARM_MAX_MEMORY_MIB"
    else:
        memory, source = _MEMORY_SHARE * _physical_memory_bytes(), "80 % of this machine's RAM"
    return memory, (max_events if max_events is not None else DEFAULT_MAX_EVENTS), source


def _size(n_bytes: float) -> str:
    for unit, scale in (("TiB", 1024.0**4), ("GiB", 1024.0**3), ("MiB", MIB)):
        if n_bytes >= scale:
            value = n_bytes / scale
            return f"{value:,.1f} {unit}" if value < 1e6 else f"{value:.2g} {unit}"
    return f"{n_bytes:.0f} B"


def check_runnable(sc: Scenario) -> Estimate:
    """The estimate, or a one-line :class:`ScenarioError` if the run cannot be done here."""
    est = estimate(sc)
    max_memory, max_events, source = limits()
    if not est.memory_bytes <= max_memory:
        raise ScenarioError(
            f"{est.memory_field}: the run needs an estimated {_size(est.memory_bytes)} of memory, more "
            f"than the {_size(max_memory)} allowed ({source}); on a bigger machine set "
            f"NETSWARM_MAX_MEMORY_MIB")
    if not est.events <= max_events:
        hours = est.events / _EVENTS_PER_S / 3600.0
        raise ScenarioError(
            f"{est.events_field}: the run would take an estimated {est.events:.2g} events (about "
            f"{hours:.2g} h), more than the limit of {max_events:.2g}; set NETSWARM_MAX_EVENTS to run it")
    return est
