"""netswarm: discrete-event network co-simulation of self-adaptive swarm-robot collective motion.

The public API (``docs/api.md``)::

    import netswarm
    scenario = netswarm.load_scenario("scenarios/paper/fig4_sine_leaderless.toml")
    result = netswarm.run(scenario, seed=1)          # to the end, optionally logging to MCAP
    sim = netswarm.Simulation(scenario, seed=1)      # or event by event, looking in between
    sim.run(until_s=100.0); sim.state(); sim.table(0); sim.metrics()

Names are imported on first use, so ``import netswarm`` stays cheap for the command line.
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

from netswarm.version import __version__

if TYPE_CHECKING:
    from netswarm.api import run
    from netswarm.config import Scenario, ScenarioError, load_scenario
    from netswarm.metrics import RunMetrics
    from netswarm.result import RunResult
    from netswarm.simulation import Simulation, SimulationEnded, SwarmState

# Public name -> the module that defines it.
_HOMES = {
    "load_scenario": "netswarm.config",
    "Scenario": "netswarm.config",
    "ScenarioError": "netswarm.config",
    "run": "netswarm.api",
    "RunResult": "netswarm.result",
    "RunMetrics": "netswarm.metrics",
    "Simulation": "netswarm.simulation",
    "SimulationEnded": "netswarm.simulation",
    "SwarmState": "netswarm.simulation",
}

__all__ = ["RunMetrics", "RunResult", "Scenario", "ScenarioError", "Simulation", "SimulationEnded",
           "SwarmState", "__version__", "load_scenario", "run"]


def __getattr__(name: str) -> Any:
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module 'netswarm' has no attribute {name!r}")
    value = getattr(import_module(home), name)
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
