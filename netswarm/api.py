"""``netswarm.run``: one scenario and seed to the end, as a library call.

The command line's ``netswarm run`` without the printing: it takes a :class:`~netswarm.config.Scenario`
or a scenario file, optionally writes the run's MCAP log (which replays in Foxglove), and returns the
:class:`~netswarm.sim.RunResult`. The log follows the command line's rules: its place is checked before
the run starts, it is written under a temporary name and renamed when complete, and a run that fails or
is interrupted leaves it marked incomplete rather than corrupt.
"""

from __future__ import annotations

import os
from pathlib import Path

from netswarm.config import Scenario, load_scenario
from netswarm.record.recorder import Recorder
from netswarm.sim import ProgressFn, RunResult
from netswarm.sim import run as _run_scenario

__all__ = ["run"]


def run(scenario: Scenario | str | os.PathLike[str], seed: int | None = None, *,
        mcap: str | os.PathLike[str] | None = None, scene_rate_hz: float = 2.0,
        recorder: Recorder | None = None, progress: ProgressFn | None = None) -> RunResult:
    """Simulate ``scenario`` (a Scenario or a TOML file) with ``seed`` (default: the scenario's own).

    ``mcap``: write the run's log there (as ``netswarm run --mcap``; ``scene_rate_hz`` is its 3-D scene
    rate). ``recorder``: any other :class:`~netswarm.record.recorder.Recorder` (not with ``mcap``).
    ``progress(now_s, max_time_s)`` is called after every control round.
    """
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(os.fspath(scenario))
    s = sc.seed if seed is None else seed
    if mcap is None:
        return _run_scenario(sc, s, recorder=recorder, progress=progress)
    if recorder is not None:
        raise ValueError("mcap: give a log path or a recorder, not both")
    from netswarm.outputs import check_output_file
    from netswarm.record.mcap_sink import McapRecorder

    path = Path(mcap)
    check_output_file(path, "mcap")
    with McapRecorder(sc, s, path=path, scene_rate_hz=scene_rate_hz,
                      command=["netswarm.run", os.fspath(path)]) as rec:
        return _run_scenario(sc, s, recorder=rec, progress=progress)
