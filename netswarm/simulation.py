"""A run a notebook drives: :class:`Simulation`, in the manner of SimPy's ``Environment``.

:func:`netswarm.run` runs a scenario to its end. A :class:`Simulation` is the same run taken in the
steps a researcher wants to look between: :meth:`Simulation.step` processes one event (a HELLO sent, a
HELLO received, a control round), :meth:`Simulation.peek` says when the next one happens, and
:meth:`Simulation.run` goes on to a time or to the end. Driven to the end by any mix of these, it gives
the same :class:`~netswarm.sim.RunResult` as :func:`netswarm.run`, bit for bit: the events are the same
SimPy events in the same order.

Between events, read-only views show the two sides netswarm keeps apart (paper §II-B: a robot knows its
own GPS fix and what its neighbours' HELLOs told it):

* :meth:`Simulation.state` — ground truth and each robot's own belief about itself: true and believed
  positions, velocities, roles, hop indices, who travels, who has arrived, who is alive;
* :meth:`Simulation.table` — what one robot (or every robot) has heard: its neighbour table, possibly
  stale or missing entries;
* :meth:`Simulation.metrics` — the run's metrics as of the last control round, folded exactly as at the
  end (so a metric that is undefined so far, such as travel time before anyone arrives, is NaN).

Every array handed out is a copy marked read-only: looking never changes the run.
"""

from __future__ import annotations

import copy
import math
import os
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from netswarm.config import Scenario, load_scenario
from netswarm.metrics import RunMetrics
from netswarm.protocol.neighbours import TableView
from netswarm.record.recorder import NullRecorder, Recorder
from netswarm.sim import ProgressFn, RunResult, SwarmRun

__all__ = ["Simulation", "SimulationEnded", "SwarmState"]


class SimulationEnded(RuntimeError):
    """:meth:`Simulation.step` was called after the run's last event."""


def _frozen(a: NDArray[Any]) -> NDArray[Any]:
    out = np.array(a, copy=True)
    out.flags.writeable = False
    return out


@dataclass(frozen=True)
class SwarmState:
    """The swarm at one instant; row i is robot i. Arrays are read-only copies.

    ``true_position`` is ground truth (metrics are judged on it); ``believed_position`` is where each
    robot's own GPS puts it (its controller acts on it). ``role`` holds :class:`netswarm.radio.packets.Role`
    values; ``hop_index`` is -1 where a robot holds none.
    """

    t_s: float
    travelling: bool  # the travel clock has started (some robot has left initialisation)
    true_position: NDArray[np.float64]
    believed_position: NDArray[np.float64]
    velocity: NDArray[np.float64]
    role: NDArray[np.int64]
    hop_index: NDArray[np.int64]
    started: NDArray[np.bool_]  # the robot travels (has left initialisation)
    arrived: NDArray[np.bool_]  # the robot has declared arrival (its own belief)
    alive: NDArray[np.bool_]


class Simulation:
    """One run of ``scenario`` with ``seed`` (default: the scenario's own), driven event by event.

    ``scenario`` is a :class:`~netswarm.config.Scenario` or the path of a TOML scenario file.
    ``recorder`` (e.g. a :class:`netswarm.record.mcap_sink.McapRecorder` used as a context manager around
    the simulation) sees every event, as in :func:`netswarm.run`.
    """

    def __init__(self, scenario: Scenario | str | os.PathLike[str], seed: int | None = None, *,
                 recorder: Recorder | None = None, progress: ProgressFn | None = None) -> None:
        sc = scenario if isinstance(scenario, Scenario) else load_scenario(os.fspath(scenario))
        self._run = SwarmRun(sc, sc.seed if seed is None else seed,
                             recorder if recorder is not None else NullRecorder(), progress)
        self._result: RunResult | None = None

    # ------------------------------------------------------------------------------- identity
    @property
    def scenario(self) -> Scenario:
        return self._run.sc

    @property
    def seed(self) -> int:
        return self._run.seed

    # ------------------------------------------------------------------------------- driving
    @property
    def now_s(self) -> float:
        """Simulated time of the last processed event."""
        return float(self._run.env.now)

    @property
    def ended(self) -> bool:
        """The run is over: every event has been processed."""
        return self._run.peek() == math.inf

    @property
    def events_processed(self) -> int:
        return self._run.events_processed

    def peek(self) -> float:
        """When the next event happens; infinity once the run is over."""
        return self._run.peek()

    def step(self) -> None:
        """Process the next event; :class:`SimulationEnded` when there is none."""
        if self.ended:
            raise SimulationEnded(f"the run ended at {self._run.end_s:g} s; there is no next event")
        self._run.process_until(max_events=1)

    def run(self, until_s: float | None = None) -> RunResult | None:
        """Process every event due before ``until_s`` (simulated seconds), or to the end when it is None.

        Returns the run's result once the run is over, else None. ``until_s`` in the past is an error,
        as in SimPy.
        """
        if until_s is not None:
            if math.isnan(until_s) or until_s < self.now_s:
                raise ValueError(f"until_s: must be at least the current time {self.now_s:g} s, "
                                 f"not {until_s!r}")
            self._run.process_until(until_s)
        else:
            self._run.process_until()
        return self.result() if self.ended else None

    def result(self) -> RunResult:
        """The finished run's result (the same object on every call); an error before the run is over."""
        if self._result is None:
            if not self.ended:
                raise RuntimeError(f"the run is not over (at {self.now_s:g} s); run() it to the end first")
            self._result = self._run.finish()
        return self._result

    # ------------------------------------------------------------------------------- looking
    def state(self) -> SwarmState:
        """Ground truth and each robot's belief about itself, now."""
        r = self._run
        w = r.world
        return SwarmState(
            t_s=self.now_s, travelling=r.travelling, true_position=_frozen(w.pos),
            believed_position=_frozen(w.believed_positions()), velocity=_frozen(w.vel),
            role=_frozen(r.role), hop_index=_frozen(r.hop), started=_frozen(r.started),
            arrived=_frozen(r.controller.arrived), alive=_frozen(w.alive))

    def table(self, robot: int | None = None) -> TableView:
        """What ``robot`` has heard (rows whose ``owner`` is ``robot``), or every robot's table when
        None: its neighbour table as its controller reads it, entries not yet expired."""
        n = self._run.n
        if robot is not None and not 0 <= robot < n:
            raise ValueError(f"robot: must be in [0, {n - 1}], not {robot}")
        view = self._run.current_view()
        keep = slice(None) if robot is None else view.owner == robot
        columns = {f.name: _frozen(getattr(view, f.name)[keep]) for f in fields(view) if f.name != "fields"}
        return replace(view, **columns, fields={k: _frozen(v[keep]) for k, v in view.fields.items()})

    def metrics(self) -> RunMetrics:
        """The run's metrics as of the last control round (before the first one: an error)."""
        r = self._run
        if self._result is not None:
            return self._result.metrics
        if r.medium.pairs is None:
            raise RuntimeError("no control round has run yet: step() or run() first")
        # The HELLOs sent so far are decided first (the batched medium decides them at the next step;
        # deciding them now changes nothing), and the counters copied so that folding mid-run leaves
        # the run's own untouched.
        r.medium.catch_up()
        return r.metrics_so_far(copy.deepcopy(r.medium.counters))

    @property
    def events(self) -> tuple[tuple[float, str, dict[str, Any]], ...]:
        """Protocol events so far (travel start, claims, walks, failures): (t_s, kind, data)."""
        return tuple(self._run.protocol_events)
